"""The sketch's pin map, read from its one pin-map header (hal/pins.h), and
the ATmega328P's compare outputs: what the co-simulation needs to decode the
motor inputs and to drive the encoder and marker pins as the wiring does.

Read, not copied: a rewired pins.h moves the co-simulation's pins with it.
"""
import re
from pathlib import Path

from shared.errors import AlexError

REPO_ROOT = Path(__file__).resolve().parents[3]
PINS_HEADER = REPO_ROOT / "firmware_arduino" / "alex" / "src" / "hal" / "pins.h"

BIT_NAMES = ("LEFT_IN1", "LEFT_IN2", "RIGHT_IN1", "RIGHT_IN2", "MOTOR_SLEEP", "LEFT_A",
             "LEFT_B", "RIGHT_A", "RIGHT_B", "MARKER_TICK", "MARKER_CONTROL")

# ATmega328P datasheet: each compare output's pin, its timer control register
# (data space), the COMx1:COMx0 bits' position, its OCR (data space, bytes).
COMPARE_OUTPUTS = {
    "PD6": ("OC0A", 0x44, 6, 0x47, 1), "PD5": ("OC0B", 0x44, 4, 0x48, 1),
    "PB1": ("OC1A", 0x80, 6, 0x88, 2), "PB2": ("OC1B", 0x80, 4, 0x8A, 2),
    "PB3": ("OC2A", 0xB0, 6, 0xB3, 1), "PD3": ("OC2B", 0xB0, 4, 0xB4, 1),
}


class PinMapError(AlexError):
    """The sketch's pin map cannot be read, or wires something the decoder has not."""


class FirmwareBrainError(PinMapError):
    """The firmware does something the co-simulation cannot map onto the plant."""


def read_pin_map(path=PINS_HEADER):
    """{'LEFT_IN1': 'PD5', ...}: the pins' names only. The *_REVERSED flags are
    the firmware's, compiled into the ELF; the robot's own wiring is the
    plant's ([wiring], host/sim/params.py)."""
    try:
        text = Path(path).read_text()
    except OSError as error:
        raise PinMapError("cannot read the sketch's pin map %s: %s"
                          % (path, error.strerror or error)) from None
    pins = {}
    for name in BIT_NAMES:
        found = re.search(r"\b%s_BIT\s*=\s*P([BCD])([0-7])\s*;" % name, text)
        if not found:
            raise PinMapError("%s has no `%s_BIT = P<port><bit>;`" % (path, name))
        pins[name] = "P%s%s" % found.groups()
    for name in ("LEFT_IN1", "LEFT_IN2", "RIGHT_IN1", "RIGHT_IN2"):
        if pins[name] not in COMPARE_OUTPUTS:
            raise PinMapError("%s puts %s on %s, which is no timer compare output: the "
                              "co-simulation decodes PWM from OC0A/B, OC1A/B, OC2A/B only"
                              % (path, name, pins[name]))
    return pins
