"""The two DRV8833 bridges as the firmware drives them, read back from the
AVR's registers: each wheel's signed PWM for the plant.

The sketch drives slow decay (firmware_arduino/alex/src/hal/motors.cpp), the
mode the plant models (host/sim/plant.py): forward is IN1 high and the PWM on
IN2, so the bridge drives while IN2 is low and brakes while it is high; reverse
is the mirror; PWM 0 is both inputs high, a brake. An input is either a plain
pin (its port latch) or a timer's compare output in non-inverting fast PWM at
TOP 0xFF, high for OCR of 255 here (OCR + 1 of 256 on the chip: at most 0.4 %
of full scale, not modelled). The bridge's drive is then IN1's high share
minus IN2's: what reaches the motor's leads. pins.h's *_MOTOR_REVERSED flags
are the firmware's business (hal/motors.cpp applies them); whether the leads
are swapped is the plant's ([wiring] in host/sim/params.py).

A bridge with no input high while the drivers are awake (both low: coast; or
a PWM against a low pin: fast decay) is refused by name: the plant would run
it as a brake or as slow decay, and the co-simulation would quietly differ
from the board.
"""
from host.sim.avr.firmware_pins import COMPARE_OUTPUTS, FirmwareBrainError

PORT_REGISTERS = 0x23      # PINB; DDRB, PORTB, PINC ... PORTD follow (data space)
TIMER_BLOCK_BYTES = 12     # TCCRnA up to the last OCRn (Timer1's OCR1BH at +11)
PWM_MAX = 255
COM_OFF, COM_NON_INVERTING = 0, 2


class MotorBridges:
    def __init__(self, pins):
        """pins: host/sim/avr/firmware_pins.py read_pin_map()'s."""
        self._blocks = []           # the timers' register blocks the motor inputs use
        self._wheels = (self._wheel(pins, "LEFT"), self._wheel(pins, "RIGHT"))
        sleep = pins["MOTOR_SLEEP"]
        self._sleep_port, self._sleep_bit = "BCD".index(sleep[1]), int(sleep[2])

    def _wheel(self, pins, wheel):
        """Per input: (port, bit, timer block index, COM shift, OCR offset and
        size) into the register blocks decode() reads."""
        inputs = []
        for side in ("IN1", "IN2"):
            pin = pins["%s_%s" % (wheel, side)]
            _, control, com_shift, ocr, ocr_size = COMPARE_OUTPUTS[pin]
            if control not in self._blocks:
                self._blocks.append(control)
            inputs.append(("BCD".index(pin[1]), int(pin[2]), self._blocks.index(control),
                           com_shift, ocr - control, ocr_size))
        return inputs

    def decode(self, memory):
        """(left_pwm, right_pwm), signed, -255..255: each bridge's drive, from
        memory.read(address, n) (host/sim/avr/uno_sim.py UnoSim's data space);
        0, 0 while the drivers sleep."""
        io = memory.read(PORT_REGISTERS, 9)         # PINB DDRB PORTB PINC ... PORTD
        ports = (io[2], io[5], io[8])               # the output latches: what an output drives
        if not (ports[self._sleep_port] >> self._sleep_bit) & 1:
            return 0, 0
        blocks = [memory.read(control, TIMER_BLOCK_BYTES) for control in self._blocks]
        out = []
        for inputs in self._wheels:
            levels = []
            described = []
            for port, bit, block, com_shift, ocr, ocr_size in inputs:
                registers = blocks[block]
                com = (registers[0] >> com_shift) & 3
                if com == COM_NON_INVERTING:
                    duty = registers[ocr] | (registers[ocr + 1] << 8 if ocr_size == 2 else 0)
                    levels.append(min(PWM_MAX, duty))
                    described.append("PWM %d of 255" % levels[-1])
                elif com == COM_OFF:
                    levels.append(PWM_MAX if (ports[port] >> bit) & 1 else 0)
                    described.append("high" if levels[-1] else "low")
                else:
                    raise FirmwareBrainError("a motor input's compare output is in mode COM=%d "
                                             "(only 0, off, and 2, non-inverting PWM, are "
                                             "decoded)" % com)
            if "high" not in described:
                raise FirmwareBrainError("a DRV8833 bridge's inputs are IN1 %s, IN2 %s while "
                                         "the drivers are awake: not the slow decay the sketch "
                                         "drives (one input high, the other high or its PWM)"
                                         % tuple(described))
            in1, in2 = levels
            out.append(in1 - in2)
        return out[0], out[1]
