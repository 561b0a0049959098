"""The bring-up check: each wheel driven alone, open loop, and what the two
encoders counted, read against docs/firmware.md's wiring table.

With the robot on blocks (wheels off the ground), a forward PWM on one motor
should turn that wheel forward and make its own encoder count up, the other
not at all. The count alone cannot tell a reversed motor from a reversed
encoder (both count down), so the verdict says what each possibility means
and the student, watching the wheel, picks one. The fixes are the flags of
firmware_arduino/alex/src/hal/pins.h, flipped (true to false or false to
true: the check cannot read what the firmware was built with), or the wires.
"""
from shared.errors import AlexError
from shared.protocol import messages as m

from host.link.errors import LinkTimeout

CHECK_PWM = 120          # above the TT motors' breakaway (~40-50) with margin
CHECK_MS = 1000
# Fewer ticks than this is no turn: a wheel at PWM 120 for a second turns about
# a revolution (192 ticks on the seed's encoders).
MIN_TICKS = 5
# The other wheel's count, as a share of the driven one's, beyond which it
# turned too (on the ground the braked wheel is dragged a few per cent).
DRAG_FRACTION = 10
POLL_S = 0.05
END_GRACE_S = 3.0        # after the drive's own duration, before giving up on it

# docs/firmware.md's wiring table (hal/pins.h; tests/test_wheel_check.py keeps
# the two in step): each wheel's motor inputs and encoder channels as the Uno
# labels them.
WIRING = {
    "left": {"in1": "D5", "in2": "D6", "a": "D2", "b": "D4"},
    "right": {"in1": "D9", "in2": "D10", "a": "D3", "b": "D7"},
}
PINS_H = "firmware_arduino/alex/src/hal/pins.h"


class CheckError(AlexError):
    """The check cannot run now (the robot is moving)."""


class WheelCount:
    """What one wheel's drive counted: its own encoder's ticks and the other's."""

    def __init__(self, wheel, pwm, duration_ms, own_ticks, other_ticks, end_state):
        self.wheel = wheel
        self.pwm = pwm
        self.duration_ms = duration_ms
        self.own_ticks = own_ticks
        self.other_ticks = other_ticks
        self.end_state = end_state


def other_wheel(wheel):
    return "right" if wheel == "left" else "left"


def count_wheel(session, wheel, clock, pwm=CHECK_PWM, duration_ms=CHECK_MS):
    """Drives wheel ("left" or "right") alone forward at pwm (1..255) for duration_ms with
    DRIVE_OPEN_LOOP, waits for the drive to end (STOP if it does not) and
    returns the WheelCount. clock: monotonic() and sleep()."""
    before = session.status()
    if before["state"] in m.MOTION_STATES:
        raise CheckError("the robot is %s: stop it first (stop), then check"
                         % before["state_name"])
    session.drive(pwm if wheel == "left" else 0, pwm if wheel == "right" else 0, duration_ms)
    deadline = clock.monotonic() + duration_ms / 1000.0 + END_GRACE_S
    while True:
        clock.sleep(POLL_S)
        after = session.status()
        if after["state"] not in m.MOTION_STATES:
            break
        if clock.monotonic() >= deadline:
            session.stop()
            raise LinkTimeout("the %d ms drive of the %s wheel was still %s after %.1f s: "
                              "stopped" % (duration_ms, wheel, after["state_name"],
                                           duration_ms / 1000.0 + END_GRACE_S))
    own, other = ("left_ticks", "right_ticks") if wheel == "left" else \
        ("right_ticks", "left_ticks")
    return WheelCount(wheel, pwm, duration_ms, after[own] - before[own],
                      after[other] - before[other], after["state_name"])


def verdict(count):
    """The lines that say what count means for the wiring."""
    wheel, other = count.wheel, other_wheel(count.wheel)
    own, across = count.own_ticks, count.other_ticks
    pins, other_pins = WIRING[wheel], WIRING[other]
    flag = wheel.upper()
    lines = ["%s wheel: PWM %+d for %.1f s: %s encoder %+d ticks, %s encoder %+d" % (
        wheel, count.pwm, count.duration_ms / 1000.0, wheel, own, other, across)]
    if count.end_state != "IDLE":
        lines.append("  the drive ended %s, not IDLE: the counts may be short" % count.end_state)
    if abs(own) < MIN_TICKS and abs(across) < MIN_TICKS:
        lines += [
            "  neither encoder counted: the %s wheel did not turn, or its encoder does not count." % wheel,
            "  if it did not turn: check the motor battery on the DRV8833's VM, %s and %s to its "
            "AIN1 and AIN2, nSLEEP on D8, or try a higher PWM (check %s 200)."
            % (pins["in1"], pins["in2"], wheel),
            "  if it turned: check the %s encoder's channel A on %s, B on %s, and its 5 V and GND."
            % (wheel, pins["a"], pins["b"])]
        return lines
    if abs(across) >= MIN_TICKS and abs(across) > abs(own):
        lines.append(
            "  the %s encoder counted, not the %s one: the encoders (%s/%s and %s/%s) or the "
            "motors (%s/%s and %s/%s) are swapped left for right: swap one pair back."
            % (other, wheel, pins["a"], pins["b"], other_pins["a"], other_pins["b"],
               pins["in1"], pins["in2"], other_pins["in1"], other_pins["in2"]))
        return lines
    if abs(across) >= max(MIN_TICKS, abs(own) // DRAG_FRACTION):
        lines.append("  the %s encoder counted too: put the robot on blocks, so that only the "
                     "driven wheel turns, and check again." % other)
    if own > 0:
        lines += [
            "  if the %s wheel turned forward (the robot would roll forward): its motor and "
            "encoder are right." % wheel,
            "  if it turned backward: both are reversed: flip %s_MOTOR_REVERSED and "
            "%s_ENCODER_REVERSED in %s (or swap the motor's leads and the encoder's "
            "%s and %s wires)." % (flag, flag, PINS_H, pins["a"], pins["b"])]
    else:
        lines += [
            "  its encoder counted down for a forward PWM: the motor or the encoder is reversed.",
            "  if the %s wheel turned forward: the encoder is: flip %s_ENCODER_REVERSED in "
            "%s (or swap its %s and %s wires)." % (wheel, flag, PINS_H, pins["a"], pins["b"]),
            "  if it turned backward: the motor is: flip %s_MOTOR_REVERSED in %s (or "
            "swap its leads on the DRV8833's AOUT1 and AOUT2)." % (flag, PINS_H)]
    return lines
