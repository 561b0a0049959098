"""One wheel's position controller: PIDFixed, or FuzzyPIDFixed over it.

Setpoint and measurement are that wheel's progress in ticks along the motion
(both start at 0); the output is the signed command that motor_output.py
turns into a PWM. Gains are changed bumplessly on the fly (seed Ch. 3 retunes
them every step; SET_GAINS may change them mid-motion): PIDFixed's bumpless
set_gains_q16 moves the P and D change into the integral, and a new fuzzy
tuner wraps the same PID, keeping its last error so EC has no spike.

Configuration (build, apply) may allocate; update() does not.
"""
from shared.errors import ConfigError
from shared.fuzzy_pid import FuzzyPIDFixed, FuzzyTuning
from shared.pid import DELTA_FRACTION_BITS, OUTPUT_FRACTION_BITS, PIDFixed
from shared.drive.motor_output import PWM_MAX as PWM_LIMIT

GAIN_Q16 = 65536.0
# The fuzzy universes are [-3, 3] (seed Fig 3.2-3.6): a gain can move by 3 scales.
UNIVERSE_HALF = 3


def tuning_from_q16(base_q16, ke_q16, kec_q16, scales_q16):
    """The fuzzy tuner of one axis: Kp = Kp0 + dKp * kp_scale, each gain kept
    within Kp0 +- 3 * kp_scale (the universe's reach) and never below 0."""
    scales = [s / GAIN_Q16 for s in scales_q16]
    ranges = []
    for g in range(3):
        base = base_q16[g] / GAIN_Q16
        reach = UNIVERSE_HALF * abs(scales[g])
        ranges.append((max(0.0, base - reach), base + reach))
    if ke_q16 <= 0 or kec_q16 <= 0:
        raise ConfigError("fuzzy ke and kec must be > 0")
    return FuzzyTuning(ke_q16 / GAIN_Q16, kec_q16 / GAIN_Q16, scales, ranges)


def applied_gains_q16(pid):
    """The gains PIDFixed really multiplies by (15-bit mantissas), as Q16."""
    return (_applied(pid.kp_mantissa, 16 - OUTPUT_FRACTION_BITS - pid.kp_shift),
            _applied(pid.ki_mantissa, 16 - OUTPUT_FRACTION_BITS - pid.ki_shift),
            _applied(pid.kd_mantissa, 16 + DELTA_FRACTION_BITS - OUTPUT_FRACTION_BITS
                     - pid.kd_shift))


def _applied(mantissa, exponent):
    return mantissa * (1 << exponent) if exponent >= 0 else mantissa


class WheelController:
    def __init__(self, pwm_limit=PWM_LIMIT, fuzzy_system=None):
        self.pwm_limit = pwm_limit
        self.fuzzy_system = fuzzy_system  # None: the seed's Tab 3.1-3.3
        self.pid = PIDFixed(0, 0, 0, -pwm_limit, pwm_limit)
        self.fuzzy = None

    def apply(self, gains_q16, fuzzy, ke_q16=0, kec_q16=0, scales_q16=(0, 0, 0),
              bumpless=False):
        """New gains (kp, ki, kd in Q16); with fuzzy, a tuner around them.
        Raises ConfigError (nothing changed) if the fixed-point path cannot hold them."""
        tuner = None
        if fuzzy:
            probe = PIDFixed(gains_q16[0], gains_q16[1], gains_q16[2],
                             -self.pwm_limit, self.pwm_limit)
            tuner = FuzzyPIDFixed(probe, tuning_from_q16(gains_q16, ke_q16, kec_q16,
                                                         scales_q16), self.fuzzy_system)
        self.pid.set_gains_q16(gains_q16[0], gains_q16[1], gains_q16[2], bumpless)
        if tuner is not None:
            tuner.pid = self.pid
            if self.fuzzy is not None and bumpless:
                tuner.last_error = self.fuzzy.last_error
                tuner.started = self.fuzzy.started
        self.fuzzy = tuner

    def reset(self):
        if self.fuzzy is not None:
            self.fuzzy.reset(0)
        else:
            self.pid.reset(0)

    def update(self, setpoint_ticks, measured_ticks):
        if self.fuzzy is not None:
            return self.fuzzy.update(setpoint_ticks, measured_ticks)
        return self.pid.update(setpoint_ticks, measured_ticks)

    def gains_in_use_q16(self):
        """(kp, ki, kd) of the last step: after fuzzy tuning when it is on."""
        pid = self.pid
        return pid.kp_q16, pid.ki_q16, pid.kd_q16
