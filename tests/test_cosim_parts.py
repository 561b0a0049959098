"""The co-simulation's parts that need no AVR toolchain: the command grid of
`alex twin --script`, the pin map read from hal/pins.h, the motor bridges
decoded from the AVR's registers, and the named errors of --firmware before
anything is simulated."""
import pytest

from conftest import run_alex
from host.sim.build import make_twin
from host.sim.avr.firmware_motors import MotorBridges
from host.sim.avr.firmware_pins import FirmwareBrainError, PinMapError, read_pin_map
from host.sim.sim_port import GRID_PHASE_MS, SimTimePort
from shared.drive.config import CONTROL_PERIOD_MS
from shared.protocol import frame as framing
from shared.protocol import messages as m

PINS = """
static const uint8_t LEFT_IN1_BIT = PD5;
static const uint8_t LEFT_IN2_BIT = PD6;
static const uint8_t RIGHT_IN1_BIT = PB1;
static const uint8_t RIGHT_IN2_BIT = PB2;
static const uint8_t MOTOR_SLEEP_BIT = PB0;
static const bool LEFT_MOTOR_REVERSED = false;
static const bool RIGHT_MOTOR_REVERSED = true;
static const uint8_t LEFT_A_BIT = PD2;
static const uint8_t LEFT_B_BIT = PD4;
static const uint8_t RIGHT_A_BIT = PD3;
static const uint8_t RIGHT_B_BIT = PD7;
static const bool LEFT_ENCODER_REVERSED = false;
static const bool RIGHT_ENCODER_REVERSED = false;
static const uint8_t MARKER_TICK_BIT = PC0;
static const uint8_t MARKER_CONTROL_BIT = PC1;
"""


def test_the_pin_map_is_read_from_the_header(tmp_path):
    header = tmp_path / "pins.h"
    header.write_text(PINS)
    pins = read_pin_map(header)
    assert pins["LEFT_IN1"] == "PD5" and pins["RIGHT_IN2"] == "PB2"
    assert pins["LEFT_A"] == "PD2" and pins["MARKER_CONTROL"] == "PC1"
    assert not any(name.endswith("REVERSED") for name in pins)   # the ELF's, not the cosim's
    header.write_text(PINS.replace("LEFT_B_BIT = PD4", "LEFT_B = PD4"))
    with pytest.raises(PinMapError, match="LEFT_B_BIT"):
        read_pin_map(header)
    header.write_text(PINS.replace("RIGHT_IN1_BIT = PB1", "RIGHT_IN1_BIT = PB4"))
    with pytest.raises(PinMapError, match="no timer compare output"):
        read_pin_map(header)
    with pytest.raises(PinMapError, match="cannot read"):
        read_pin_map(tmp_path / "none.h")


class Recorder:
    """Wraps a twin's write() to note the simulated ms of every command."""

    def __init__(self, twin):
        self.times = []
        self.twin = twin
        original = twin.write

        def write(data):
            self.times.append(twin.now_ms)
            original(data)
        twin.write = write


class Registers:
    """The ATmega328P's data space as far as the bridges read it."""
    PORTB, PORTD, TCCR0A, OCR0A, OCR0B, TCCR1A, OCR1A, OCR1B = \
        0x25, 0x2B, 0x44, 0x47, 0x48, 0x80, 0x88, 0x8A

    def __init__(self):
        self.memory = bytearray(0x100)

    def read(self, address, n):
        return bytes(self.memory[address:address + n])

    def awake_braking(self):
        """As hal/motors.cpp leaves set-up: every input a plain high pin,
        every compare register 255, the drivers awake (nSLEEP, PB0)."""
        self.memory[self.PORTD] = 0x60                  # D5, D6
        self.memory[self.PORTB] = 0x07                  # D9, D10, nSLEEP D8
        for ocr in (self.OCR0A, self.OCR0B, self.OCR1A, self.OCR1B):
            self.memory[ocr] = 0xFF
        self.memory[self.TCCR0A] = 0x03                 # fast PWM, compare outputs off
        self.memory[self.TCCR1A] = 0x01
        return self


def bridges(tmp_path):
    header = tmp_path / "pins.h"
    header.write_text(PINS)     # RIGHT_MOTOR_REVERSED true: the decoder must not apply it
    return MotorBridges(read_pin_map(header))


def test_bridges_in_slow_decay_give_the_signed_pwm(tmp_path):
    decoder = bridges(tmp_path)
    r = Registers()
    r.memory[r.TCCR0A] = 0x80                           # drivers asleep: 0 whatever else
    assert decoder.decode(r) == (0, 0)
    r = Registers().awake_braking()
    assert decoder.decode(r) == (0, 0)                  # both inputs high: brake
    # left forward 150: IN1 (D5) high, IN2 (OC0A) high for 255 - 150
    r.memory[r.TCCR0A] |= 0x80
    r.memory[r.OCR0A] = 105
    # the right bridge backward 200, IN1 (OC1A) PWM'd: the drive the leads get,
    # whatever pins.h says of that motor (the firmware applies its flag)
    r.memory[r.TCCR1A] |= 0x80
    r.memory[r.OCR1A] = 55
    assert decoder.decode(r) == (150, -200)
    r.memory[r.OCR0A] = 0                               # full drive: IN2 high 0 of 255
    r.memory[r.TCCR1A] &= 0x0F                          # the right bridge back to a brake
    assert decoder.decode(r) == (255, 0)


@pytest.mark.parametrize("writes, state", [
    ({"PORTD": 0x00}, "IN1 low, IN2 low"),                                   # coast
    ({"PORTD": 0x00, "TCCR0A": 0x23, "OCR0B": 90}, "IN1 PWM 90 of 255, IN2 low"),  # fast decay
    ({"TCCR0A": 0xA3, "OCR0B": 90, "OCR0A": 20}, "IN1 PWM 90 of 255, IN2 PWM 20 of 255"),
])
def test_a_bridge_the_plant_cannot_model_is_refused(tmp_path, writes, state):
    r = Registers().awake_braking()
    for name, value in writes.items():
        r.memory[getattr(Registers, name)] = value
    with pytest.raises(FirmwareBrainError, match=state):
        bridges(tmp_path).decode(r)


def test_script_commands_go_out_on_the_control_grid():
    twin = make_twin("flat", 0)
    recorder = Recorder(twin)
    port = SimTimePort(twin, grid_ms=CONTROL_PERIOD_MS)
    ping = b"\x00" + framing.encode_frame(m.COMMAND, 1, m.BY_NAME["PING"].msg_id)
    returned = []
    for wait_ms in (0, 3, 17, 40):
        port.advance_ms(wait_ms)
        port.write(ping)
        returned.append(twin.now_ms)
    assert all(t % CONTROL_PERIOD_MS == GRID_PHASE_MS for t in recorder.times), recorder.times
    assert all(t % CONTROL_PERIOD_MS == GRID_PHASE_MS for t in returned), returned
    assert all(b > a for a, b in zip(recorder.times, returned))
    assert port.in_waiting > 0                  # the replies came back
    plain = SimTimePort(make_twin("flat", 0))   # without a grid: at once, back in 1-2 ms
    plain.advance_ms(3)
    plain.write(ping)
    assert plain.twin.now_ms <= 3 + 2


def test_firmware_errors_are_named_before_anything_runs(tmp_path):
    script = tmp_path / "s.txt"
    script.write_text("ping\n")
    fake = tmp_path / "fake.elf"
    fake.write_bytes(b"\x7fELF" + bytes(60))
    for target, words in ((tmp_path / "none.elf", ["no such file", "make -C firmware_arduino"]),
                          (script, ["not an ELF"]),
                          (tmp_path, ["directory"]),
                          (fake, ["another machine", "avr-gcc"])):
        for command in (["twin", "--firmware", str(target), "--script", str(script)],
                        ["demo", "--firmware", str(target)],
                        ["compare", "--courses", "1", "--firmware", str(target)]):
            result = run_alex(command, timeout=60)
            assert result.returncode == 2, (command, result.stdout, result.stderr)
            assert len(result.stderr.strip().splitlines()) == 1, result.stderr
            assert all(w in result.stderr for w in words), result.stderr
