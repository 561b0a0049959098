"""One wheel's position controller: PIDFixed, or the Uno's fuzzy-PID.

Setpoint and measurement are that wheel's progress in ticks along the motion
(both start at 0); the output is the signed command that motor_output.py
turns into a PWM. With fuzzy off it is PIDFixed; with fuzzy on it is
FuzzyPIDUno (shared/fuzzy_pid_uno.py), the closed-form integer path the Uno
runs in ~2,300 cycles, because the firmware ports this brain and must give the
same integers (the general FuzzyPIDFixed stays for arbitrary .fis systems).

Gains change on the fly bumplessly (seed Ch. 3 retunes them every step;
SET_GAINS may change them mid-motion): the P and D change goes into the
integral. A new fuzzy tuner (its gain ranges follow the base gains) takes over
the running controller's state, so nothing jumps either when fuzzy is
switched on or off mid-motion.

Configuration (apply) may allocate; update() does not.
"""
from shared.errors import ConfigError
from shared.fixed import shr_round
from shared.fuzzy_pid import FuzzyTuning
from shared.fuzzy_pid_uno import FuzzyPIDUno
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
    # A term is mantissa * signal / 2**shift in Q12 output units, so the gain is
    # mantissa / 2**(shift + 12) (and the D signal carries 4 more fraction bits).
    return (_to_q16(pid.kp_mantissa, pid.kp_shift + OUTPUT_FRACTION_BITS),
            _to_q16(pid.ki_mantissa, pid.ki_shift + OUTPUT_FRACTION_BITS),
            _to_q16(pid.kd_mantissa, pid.kd_shift + OUTPUT_FRACTION_BITS
                    - DELTA_FRACTION_BITS))


def _to_q16(mantissa, fraction_bits):
    """mantissa / 2**fraction_bits as Q16 (exact when fraction_bits <= 16)."""
    if fraction_bits <= 16:
        return mantissa * (1 << (16 - fraction_bits))
    return shr_round(mantissa, fraction_bits - 16)


class WheelController:
    def __init__(self, pwm_limit=PWM_LIMIT, fuzzy_system=None):
        self.pwm_limit = pwm_limit
        self.fuzzy_system = fuzzy_system  # None: the seed's Tab 3.1-3.3
        self.pid = PIDFixed(0, 0, 0, -pwm_limit, pwm_limit)
        self.fuzzy = None
        self.gains_q16 = [0, 0, 0]        # in use at the last step (telemetry)

    def apply(self, gains_q16, fuzzy, ke_q16=0, kec_q16=0, scales_q16=(0, 0, 0),
              bumpless=False):
        """New gains (kp, ki, kd in Q16); with fuzzy, a tuner around them.
        Raises ConfigError (nothing changed) if the integer path cannot hold them."""
        if fuzzy:
            base = [g / GAIN_Q16 for g in gains_q16]
            tuner = FuzzyPIDUno(base, tuning_from_q16(gains_q16, ke_q16, kec_q16, scales_q16),
                                -self.pwm_limit, self.pwm_limit, self.fuzzy_system)
            if bumpless:
                self._hand_over(tuner)
                tuner.set_gain_mantissas(tuner.base_mantissa[0], tuner.base_mantissa[1],
                                         tuner.base_mantissa[2], True)
            self.fuzzy = tuner
        else:
            running_fuzzy = self.fuzzy
            self.fuzzy = None
            if bumpless and running_fuzzy is not None:
                self._take_over(running_fuzzy)
            self.pid.set_tunings(gains_q16[0], gains_q16[1], gains_q16[2], bumpless)
        self._note_gains()

    def _hand_over(self, tuner):
        """The running controller's state to a new fuzzy tuner."""
        source = self.fuzzy
        if source is not None:
            tuner.error, tuner.delta = source.error, source.delta
            tuner.last_error, tuner.started = source.last_error, source.started
            for j in range(len(tuner.offsets_q12)):
                tuner.offsets_q12[j] = source.offsets_q12[j]
        else:
            source = self.pid
            tuner.error = source.error
            tuner.delta = shr_round(source.delta_q4, DELTA_FRACTION_BITS)
            tuner.last_error, tuner.started = source.error, True
        tuner.last_measurement = source.last_measurement
        tuner.integral_q12, tuner.p_q12, tuner.d_q12 = (source.integral_q12, source.p_q12,
                                                        source.d_q12)
        tuner.output, tuner.auto = source.output, source.auto
        tuner._retune()

    def _take_over(self, source):
        """A fuzzy tuner's state to the PID that runs on without it."""
        pid = self.pid
        pid.error = source.error
        pid.delta_q4 = source.delta * (1 << DELTA_FRACTION_BITS)
        pid.delta_residual_q19 = 0
        pid.last_measurement = source.last_measurement
        pid.integral_q12, pid.p_q12, pid.d_q12 = (source.integral_q12, source.p_q12,
                                                  source.d_q12)
        pid.output, pid.auto = source.output, source.auto

    def reset(self):
        if self.fuzzy is not None:
            self.fuzzy.reset(0)
        else:
            self.pid.reset(0)
        self._note_gains()

    def update(self, setpoint_ticks, measured_ticks):
        fuzzy = self.fuzzy
        if fuzzy is not None:
            output = fuzzy.update(setpoint_ticks, measured_ticks)
            gains = self.gains_q16
            for g in range(3):
                gains[g] = _to_q16(fuzzy.gains[g], fuzzy.exponents[g])
            return output
        return self.pid.update(setpoint_ticks, measured_ticks)

    def _note_gains(self):
        fuzzy = self.fuzzy
        if fuzzy is not None:
            for g in range(3):
                self.gains_q16[g] = _to_q16(fuzzy.gains[g], fuzzy.exponents[g])
        else:
            applied = applied_gains_q16(self.pid)
            for g in range(3):
                self.gains_q16[g] = applied[g]

    def base_gains_q16(self):
        """The base gains as applied: PID mantissas, or the tuner's at its exponents."""
        fuzzy = self.fuzzy
        if fuzzy is None:
            return applied_gains_q16(self.pid)
        return tuple(_to_q16(fuzzy.base_mantissa[g], fuzzy.exponents[g]) for g in range(3))
