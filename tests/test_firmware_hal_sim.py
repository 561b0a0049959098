"""(Needs host/sim/avr/uno_sim.py, the unosim branch, and the real robot.h,
the fwbrain branch: until both are merged this module cannot import or its
sketch cannot answer HELLO.)

The sketch's hardware layer (firmware_arduino/alex/src/hal/, alex.ino) on
the real ELF in simavr (host/sim/avr/uno_sim.py), seen from the pins and
registers as a board would be:
  * from reset the motor inputs D5, D6, D9, D10 are low outputs with the
    timers' compare outputs off, and the drivers' nSLEEP (D8) is low until
    set-up; a reset in the middle of driving brings them back at once;
  * after set-up the drivers are awake with both inputs of each bridge high
    (PWM 0 brakes, as the twin's plant does at 0);
  * a wheel's PWM is on the right pin of the right timer in slow decay (IN1
    high and the inverted PWM on IN2 forward, the mirror reverse,
    docs/firmware.md) and equals the robot's PWM in TELEMETRY (read from the
    compare registers and COM bits: simavr 1.6 does not move a port pin for a
    timer's compare output, so the pin levels cannot show it); back at 0
    both inputs are high again;
  * encoder edges on D2/D4 and D3/D7 give the counts of the 2x decoding
    (A leads B: +1 per edge of A), as TELEMETRY reports them;
  * the millisecond clock is exact (Timer2): TELEMETRY's time_ms follows the
    cycle counter, and control ticks come every 160,000 cycles;
  * the watchdog is armed with WDTO_60MS, and no valid command keeps the
    loop from it for that long (each is answered, the board never resets).
"""
import struct
import subprocess

import pytest

from conftest import REPO_ROOT, require_tool
from shared.drive import config
from shared.protocol import frame as fr
from shared.protocol import messages as m

CYCLES_PER_MS = 16000
WDTCSR = 0x60
WDT_BITS = 0x2F            # WDP3, WDE, WDP2..0
WDTO_60MS_ARMED = 0x08 | 0x02    # WDE, WDP1
WATCHDOG_MS = 64                 # WDTO_60MS: 8K cycles of 128 kHz


@pytest.fixture(scope="module")
def UnoSim():
    # Imported here so that, before the harness is merged, each test fails
    # with this line instead of the whole run stopping at collection.
    try:
        from host.sim.avr.uno_sim import UnoSim as harness
    except ModuleNotFoundError as error:
        if error.name != "host.sim.avr.uno_sim":
            raise
        pytest.fail("host/sim/avr/uno_sim.py (the simavr harness) is not in this tree yet")
    return harness


@pytest.fixture(scope="module")
def elf(tmp_path_factory):
    require_tool("avr-g++", "apt-get install gcc-avr avr-libc")
    require_tool("make", "apt-get install make")
    objdir = tmp_path_factory.mktemp("hal_sim")
    result = subprocess.run(["make", "-C", str(REPO_ROOT / "firmware_arduino"),
                             "OBJDIR=%s" % objdir], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]
    return objdir / "alex.elf"


class Link:
    """Commands in, replies and telemetry out, over the simulated UART."""

    def __init__(self, sim):
        self.sim = sim
        self.decoder = fr.FrameDecoder()
        self.seq = 0
        self.frames = []

    def send(self, name, *values):
        spec = m.BY_NAME[name]
        self.seq = (self.seq + 1) & 0xFF
        payload = struct.pack(spec.layout, *values)
        self.sim.uart_send(b"\x00" + fr.encode_frame(m.COMMAND, self.seq, spec.msg_id, payload))

    def pump(self, ms):
        self.sim.run_ms(ms)
        for cycle, byte in self.sim.uart_receive_stamped():
            if self.decoder.feed_byte(byte) == fr.FRAME:
                d = self.decoder
                self.frames.append((cycle, d.kind, d.seq, d.msg_id, bytes(d.payload)))

    def replies(self, name):
        spec = m.BY_NAME[name]
        return [(cycle, struct.unpack(spec.layout, payload))
                for cycle, kind, seq, msg_id, payload in self.frames if msg_id == spec.msg_id]

    def telemetry(self):
        names = [f[0] for f in m.BY_NAME["TELEMETRY"].fields]
        return [(cycle, dict(zip(names, values))) for cycle, values in self.replies("TELEMETRY")]


BOOT_LIMIT_MS = 1000


def session(sim, telemetry_hz=50):
    """Waits for the end of set-up (nSLEEP, D8, goes high), then HELLO,
    HEARTBEAT and SET_TELEMETRY as a host does."""
    link = Link(sim)
    for _ in range(BOOT_LIMIT_MS):
        if sim.pin("D8"):
            break
        link.pump(1)
    assert sim.pin("D8"), "set-up did not finish within %d ms" % BOOT_LIMIT_MS
    link.pump(2)
    link.send("HELLO", 1)
    link.pump(10)
    assert link.replies("VERSION"), link.frames
    # the link watchdog at its longest (1 s), for the pumps of a few hundred
    # ms below with no frame in them (tests/test_link_watchdog.py tests it)
    link.send("HEARTBEAT", 1, m.WATCHDOG_MAX_MS)
    link.pump(5)
    link.send("SET_TELEMETRY", telemetry_hz)
    link.pump(3 * 1000 / telemetry_hz)
    assert link.telemetry(), link.frames
    return link


def motor_state(sim):
    """What the pins and timers drive: per input, (compare output on, OCR)."""
    t = sim.timers()
    return {"D5": (bool(t["TCCR0A"] & 0x20), t["OCR0B"]), "D6": (bool(t["TCCR0A"] & 0x80), t["OCR0A"]),
            "D9": (bool(t["TCCR1A"] & 0x80), t["OCR1A"]), "D10": (bool(t["TCCR1A"] & 0x20), t["OCR1B"])}


def wheel_pwm(sim, state, in1, in2):
    """The signed PWM of a bridge in slow decay: the input not carrying the
    PWM must be a plain high pin; the PWM'd one is high for OCR + 1 of 256
    counts, so the bridge drives for 255 - OCR (IN2's forward, IN1's back)."""
    on1, ocr1 = state[in1]
    on2, ocr2 = state[in2]
    assert not (on1 and on2), state
    for pin, on in ((in1, on1), (in2, on2)):
        assert on or sim.pin(pin) == 1, (pin, state)
    return 255 - ocr2 if on2 else (-(255 - ocr1) if on1 else 0)


def assert_braking(sim):
    """Drivers awake, every input a plain high pin: both bridges brake."""
    assert sim.pin("D8") == 1
    assert all(not on for on, _ in motor_state(sim).values()), motor_state(sim)
    for pin in ("D5", "D6", "D9", "D10"):
        assert sim.pin(pin) == 1, pin


def assert_motors_safe(sim):
    for pin in ("D5", "D6", "D9", "D10", "D8"):
        assert sim.pin(pin) == 0, pin
    ddr_d, ddr_b = sim.read_int(0x2A, 1), sim.read_int(0x24, 1)
    assert ddr_d & 0x60 == 0x60 and ddr_b & 0x07 == 0x07, (hex(ddr_d), hex(ddr_b))
    t = sim.timers()
    assert t["TCCR0A"] & 0xF0 == 0 and t["TCCR1A"] & 0xF0 == 0, t


def test_motor_inputs_low_from_reset_and_after_a_reset_while_driving(elf, UnoSim):
    with UnoSim(elf) as sim:
        sim.run(200)                      # past .init3, before the constructors end
        assert_motors_safe(sim)
        link = session(sim)
        assert_braking(sim)               # drivers woken once the PWM is set up at 0
        link.send("DRIVE_OPEN_LOOP", 150, -120, 5000)
        link.pump(300)
        state = motor_state(sim)
        assert wheel_pwm(sim, state, "D5", "D6") > 0 and wheel_pwm(sim, state, "D9", "D10") < 0, state
        sim.reset()
        sim.run(200)
        assert_motors_safe(sim)


def test_pwm_registers_carry_the_robots_pwm(elf, UnoSim):
    with UnoSim(elf) as sim:
        link = session(sim)
        for left, right in ((150, -120), (-90, 200), (0, 60), (255, -255)):
            link.send("DRIVE_OPEN_LOOP", left, right, 5000)
            link.pump(400)                # past the brain's slew limit
            last = link.telemetry()[-1][1]
            state = motor_state(sim)
            # open loop passes the commanded PWM through once slewed: the
            # registers carry exactly what was sent, sign for direction
            assert (last["left_pwm"], last["right_pwm"]) == (left, right), last
            assert (wheel_pwm(sim, state, "D5", "D6"), wheel_pwm(sim, state, "D9", "D10")) == \
                (left, right), (state, last)
        link.send("STOP")
        link.pump(50)
        assert link.telemetry()[-1][1]["left_pwm"] == link.telemetry()[-1][1]["right_pwm"] == 0
        assert_braking(sim)

def quadrature(sim, a_pin, b_pin, steps, forward, start_cycle, step_cycles=800):
    """Full quadrature cycles (4 edges each, 2 of them on A), A leading B when forward."""
    order = ((a_pin, 1), (b_pin, 1), (a_pin, 0), (b_pin, 0)) if forward else \
        ((b_pin, 1), (a_pin, 1), (b_pin, 0), (a_pin, 0))
    cycle = start_cycle
    for _ in range(steps):
        for pin, level in order:
            cycle += step_cycles
            sim.drive(pin, level, at_cycle=cycle)
    return cycle


def test_encoder_edges_counted_with_direction(elf, UnoSim):
    with UnoSim(elf) as sim:
        for pin in ("D2", "D4", "D3", "D7"):
            sim.drive(pin, 0)
        link = session(sim)
        before = link.telemetry()[-1][1]
        end = quadrature(sim, "D2", "D4", 100, True, sim.cycle)
        quadrature(sim, "D3", "D7", 30, False, sim.cycle)
        link.pump((end - sim.cycle) / CYCLES_PER_MS + 30)
        after = link.telemetry()[-1][1]
        assert after["left_ticks"] - before["left_ticks"] == 200
        assert after["right_ticks"] - before["right_ticks"] == -60


def test_the_clock_is_exact_and_the_watchdog_armed(elf, UnoSim):
    with UnoSim(elf) as sim:
        tick = sim.add_marker("PC0")
        control = sim.add_marker("PC1")
        link = session(sim, telemetry_hz=100)
        sim.marker_edges()
        link.pump(1000)
        rows = link.telemetry()
        (c0, first), (c1, last) = rows[1], rows[-1]
        elapsed_ms = last["time_ms"] - first["time_ms"]
        assert elapsed_ms > 900
        assert abs((c1 - c0) / CYCLES_PER_MS - elapsed_ms) < 1.5
        # Control ticks (a TICK pulse ending with CONTROL high) every 10 ms.
        starts, rise, control_high = [], None, False
        for cycle, marker, level in sim.marker_edges():
            if marker == control:
                control_high = bool(level)
            elif marker == tick and level:
                rise = cycle
            elif marker == tick and rise is not None and control_high:
                starts.append(rise)
        periods = sorted(b - a for a, b in zip(starts, starts[1:]))
        assert len(periods) >= 95
        assert periods[len(periods) // 2] == 10 * CYCLES_PER_MS, periods
        assert all(abs(p - 10 * CYCLES_PER_MS) < CYCLES_PER_MS for p in periods), periods
        assert sim.read_int(WDTCSR, 1) & WDT_BITS == WDTO_60MS_ARMED


def test_no_command_outlasts_the_watchdog(elf, UnoSim):
    """Each command, valid and executed, is answered without a reset; the
    longest gap between two loop passes is printed (SET_PARAMS's brain
    reconfiguration is the long one)."""
    with UnoSim(elf) as sim:
        tick_marker = sim.add_marker("PC0")
        link = session(sim)
        link.send("GET_GAINS")
        link.pump(20)
        gains = link.replies("GAINS")[-1][1]
        commands = [("SET_PARAMS",) + tuple(config.DEFAULT_PARAMS.to_wire()),
                    ("SET_GAINS",) + tuple(gains), ("GET_PARAMS",), ("GET_STATUS",),
                    ("MOVE", 200, 150), ("STOP",), ("TURN", 90, 90), ("STOP",),
                    ("DRIVE_OPEN_LOOP", 100, 100, 200), ("CLEAR",), ("SAVE",), ("PING",)]
        worst = []
        for name, *values in commands:
            sim.marker_edges()
            answered = len(link.frames)
            link.send(name, *values)
            link.pump(300)
            rises = [c for c, index, level in sim.marker_edges() if index == tick_marker and level]
            worst.append((max(b - a for a, b in zip(rises, rises[1:])) / CYCLES_PER_MS, name))
            assert sim.resets == 0, (name, worst)
            replies = [f[3] for f in link.frames[answered:] if f[1] == m.REPLY and f[2] == link.seq]
            assert replies and replies[0] != m.BY_NAME["NACK"].msg_id, (name, replies)
        print("\nlongest gap between loop passes: %.1f ms (%s)" % max(worst))
        assert max(worst)[0] < WATCHDOG_MS * 0.75, worst
