"""The Uno's fuzzy self-tuning PID: the same control law as FuzzyPIDFixed
(shared/fuzzy_pid.py), in an integer path that an ATmega328P runs cheaply:
no division and no variable shift in a step, int16 wherever the ranges allow.
docs/fuzzy.md ("The Uno's integer path") gives the formats and the error bound.

Per step (C types of the firmware port in brackets):
    error = sat(setpoint - measurement, +-ERROR_LIMIT)                 [int16]
    change = sat(error - last error, +-ERROR_LIMIT), 0 on the first step [int16]
    y_q12 = sat(zero_q12 + (sat(error, +-limit) * mantissa >> shift), 0, (N-1)*4096)
                                              the position on E's sets [int16]
    offsets_q12 = UniformCentroid(y_e, y_ec): dK's offset from its range's
                  midpoint, Q12 of the output's step                  [int16]
    gain mantissa = sat(base + (offset * slope >> slope_shift), min, max)  [int16]
and one PID step with those mantissas. Each gain g is mantissa / 2**X_g, where
the exponent X_g is fixed at configuration from the gain's allowed range (the
largest X with |range| * 2**X < 2**15), so a step has constant shifts only:
    p_q12 = kp_m * error >> (X_p - 12)     (a left shift when X < 12)    [int32]
    d_q12 = -(kd_m * delta >> (X_d - 12))   delta = measurement change   [int32]
    i_q12 += ki_m * error >> (X_i - 12), with PIDFixed's anti-windup     [int32]
    output = sat(round((p + i + d) / 2**12), out_min, out_max)          [int16]
The refinements are PIDFixed's: derivative on measurement, conditional
integration and an integral clamp, bumpless gain changes (set_gains) and
bumpless manual -> auto (set_auto). There is no derivative filter and no
reverse action here; the seed's loops use neither.
"""
import math

from shared.errors import ConfigError
from shared.fixed import saturate, shr_round, to_fixed
from shared.fuzzy.uniform import ONE_Q12, UniformCentroid
from shared.fuzzy_pid import GAIN_NAMES, SEED_ERROR_MAX_TICKS, SEED_ERROR_STEP_MAX_TICKS, \
    FuzzyTuning, _output_order, seed_gains
from shared.fuzzy_pid_rules import build_seed_system
from shared.pid import integrate_q12

INPUT_LIMIT = (1 << 29) - 1     # setpoint and measurement, as PIDFixed's
ERROR_LIMIT = (1 << 14) - 1     # error, its change and the measurement delta: int16
MANTISSA_LIMIT = (1 << 15) - 1  # gain mantissas: int16
MAX_EXPONENT = 30
TERM_FRACTION_BITS = 12         # p, i, d in Q12 PWM
TERM_LIMIT_Q12 = (1 << 27) - 1  # each term; three of them stay below 2**29
OUTPUT_LIMIT = (1 << 14) - 1    # |out_min|, |out_max|
SCALE_MANTISSA_BITS = 15        # input and slope factors: int16 mantissas


def gain_exponent(low, high):
    """The largest X <= MAX_EXPONENT with round(max|range| * 2**X) <= MANTISSA_LIMIT."""
    magnitude = max(abs(low), abs(high))
    exponent = 0
    if magnitude == 0:
        return 16
    if to_fixed(magnitude, 0) > MANTISSA_LIMIT:
        raise ConfigError(f"a gain range [{low:g}, {high:g}] is beyond the Uno path's "
                          f"int16 mantissa even at exponent 0")
    while exponent < MAX_EXPONENT and to_fixed(magnitude, exponent + 1) <= MANTISSA_LIMIT:
        exponent += 1
    return exponent


def factor_shift(factor, what):
    """factor ~= mantissa / 2**shift with |mantissa| <= 2**15 - 1, shift in 0..30."""
    if factor == 0:
        return 0, 0
    shift = 0
    while shift < 30 and abs(to_fixed(factor, shift + 1)) <= MANTISSA_LIMIT:
        shift += 1
    mantissa = to_fixed(factor, shift)
    if abs(mantissa) > MANTISSA_LIMIT:
        raise ConfigError(f"{what} {factor:g} is too large for the Uno path")
    return mantissa, shift


def scaled_term_q12(mantissa, signal, shift):
    """mantissa * signal / 2**shift in Q12, rounded and saturated; a negative
    shift is a left shift (its pre-limit keeps the product within range)."""
    product = mantissa * signal                 # < 2**15 * 2**14
    if shift > 0:
        value = shr_round(product, shift)
    elif shift == 0:
        value = product
    else:
        left = -shift
        pre_limit = TERM_LIMIT_Q12 >> left
        value = saturate(product, -pre_limit, pre_limit) * (1 << left)
    return saturate(value, -TERM_LIMIT_Q12, TERM_LIMIT_Q12)


def _mul_shift(value, mantissa, shift):
    if shift == 0:
        return value * mantissa
    return shr_round(value * mantissa, shift)


class FuzzyPIDUno:
    """The Uno's fuzzy-PID: int setpoint and measurement (ticks) in, int PWM out.

    base_gains    (kp0, ki0, kd0) per sample, as FuzzyPIDFixed's PID has them;
    tuning        a FuzzyTuning (ke, kec, scales, ranges); each range fixes its
                  gain's exponent, and set_gains accepts gains within it only;
    system        a uniform system with outputs dKp, dKi, dKd (the seed's by default).
    """

    def __init__(self, base_gains, tuning, out_min, out_max, system=None):
        if len(base_gains) != 3:
            raise ConfigError("FuzzyPIDUno needs 3 base gains (kp, ki, kd)")
        if not (isinstance(out_min, int) and isinstance(out_max, int)
                and -OUTPUT_LIMIT <= out_min < out_max <= OUTPUT_LIMIT):
            raise ConfigError(f"FuzzyPIDUno output limits must be ints with "
                              f"-{OUTPUT_LIMIT} <= out_min < out_max <= {OUTPUT_LIMIT}, "
                              f"got {out_min!r} and {out_max!r}")
        self.system = system or build_seed_system()
        self.order = _output_order(self.system)
        self.centroid = UniformCentroid(self.system)
        self.tuning = tuning
        self.out_min = out_min
        self.out_max = out_max
        self.out_min_q12 = out_min << TERM_FRACTION_BITS
        self.out_max_q12 = out_max << TERM_FRACTION_BITS
        self.integral_min_q12 = min(out_min, 0) << TERM_FRACTION_BITS
        self.integral_max_q12 = max(out_max, 0) << TERM_FRACTION_BITS
        # Inputs: y_q12 = zero_q12 + e * (k / h) * 4096, clipped to the sets.
        self.zero_q12 = [0, 0]
        self.input_mantissa = [0, 0]
        self.input_shift = [0, 0]
        self.input_limit = [0, 0]
        for index, k in enumerate((tuning.ke, tuning.kec)):
            var = self.system.inputs[index]
            h = self.centroid.input_steps[index]
            zero_q12 = to_fixed(-var.low / h, 12)
            top_q12 = self.centroid.position_max_q12[index]
            if not 0 <= zero_q12 <= top_q12:
                raise ConfigError(f"fuzzy-PID input '{var.name}': the Uno path needs 0 "
                                  f"inside [{var.low:g}, {var.high:g}]")
            mantissa, shift = factor_shift(k / h * ONE_Q12, "quantization factor")
            if mantissa <= 0:
                raise ConfigError(f"fuzzy-PID input '{var.name}': factor {k:g} is too small")
            self.zero_q12[index] = zero_q12
            self.input_mantissa[index] = mantissa
            self.input_shift[index] = shift
            # Beyond this error the position is clipped anyway.
            reach = max(zero_q12, top_q12 - zero_q12)
            self.input_limit[index] = min(ERROR_LIMIT, ((reach + 1) << shift) // mantissa + 1)
        # Gains: the exponent from the range, then base, slope and bounds as mantissas.
        self.exponents = [0, 0, 0]
        self.term_shifts = [0, 0, 0]
        self.slope_mantissa = [0, 0, 0]
        self.slope_shift = [0, 0, 0]
        self.min_mantissa = [0, 0, 0]
        self.max_mantissa = [0, 0, 0]
        self.base_mantissa = [0, 0, 0]
        self.mid_mantissa = [0, 0, 0]       # scale * (midpoint of the dK range)
        for g in range(3):
            low, high = tuning.ranges[g]
            exponent = gain_exponent(low, high)
            self.exponents[g] = exponent
            self.term_shifts[g] = exponent - TERM_FRACTION_BITS
            self.min_mantissa[g] = to_fixed(low, exponent)
            self.max_mantissa[g] = to_fixed(high, exponent)
            j = self.order[g]
            var = self.system.outputs[j]
            scale = tuning.scales[g]
            self.mid_mantissa[g] = to_fixed(scale * (var.low + var.high) / 2, exponent)
            h = self.centroid.output_steps[j]
            mantissa, shift = factor_shift(scale * h / ONE_Q12 * (1 << exponent),
                                           f"fuzzy-PID {GAIN_NAMES[g]} scale")
            self.slope_mantissa[g] = mantissa
            self.slope_shift[g] = shift
        self.offsets_q12 = [0] * len(self.system.outputs)
        self.gains = [0, 0, 0]              # the mantissas the PID runs with
        self.set_gains(base_gains[0], base_gains[1], base_gains[2], False)
        self.reset()

    # -- configuration-time conversion ------------------------------------------
    def gain_mantissas(self, kp, ki, kd):
        """Per-sample gains as mantissas at the fixed exponents; ConfigError if a
        gain lies outside its range (the firmware answers that with a NACK)."""
        result = []
        for g, value in enumerate((kp, ki, kd)):
            low, high = self.tuning.ranges[g]
            if not (isinstance(value, (int, float)) and math.isfinite(value)
                    and low <= value <= high):
                raise ConfigError(f"fuzzy-PID {GAIN_NAMES[g]} {value!r} is outside its "
                                  f"range [{low:g}, {high:g}]")
            result.append(to_fixed(value, self.exponents[g]))
        return result

    def set_gains(self, kp, ki, kd, bumpless=True):
        m = self.gain_mantissas(kp, ki, kd)
        self.set_gain_mantissas(m[0], m[1], m[2], bumpless)

    # -- run time -----------------------------------------------------------------
    def set_gain_mantissas(self, kp_m, ki_m, kd_m, bumpless=True):
        """New base gains (mantissas within [min, max]) from the next step on.
        With bumpless, the P and D change is folded into the integral, so the
        last output stands; allocation-free."""
        base = self.base_mantissa
        base[0] = saturate(kp_m, self.min_mantissa[0], self.max_mantissa[0])
        base[1] = saturate(ki_m, self.min_mantissa[1], self.max_mantissa[1])
        base[2] = saturate(kd_m, self.min_mantissa[2], self.max_mantissa[2])
        self._retune()
        if bumpless and self.auto:
            new_p = scaled_term_q12(self.gains[0], self.error, self.term_shifts[0])
            new_d = -scaled_term_q12(self.gains[2], self.delta, self.term_shifts[2])
            integral = saturate(self.integral_q12 + (self.p_q12 - new_p),
                                self.integral_min_q12, self.integral_max_q12)
            self.integral_q12 = saturate(integral + (self.d_q12 - new_d),
                                         self.integral_min_q12, self.integral_max_q12)
            self.p_q12 = new_p
            self.d_q12 = new_d

    def _retune(self):
        for g in range(3):
            gain = (self.base_mantissa[g] + self.mid_mantissa[g]
                    + _mul_shift(self.offsets_q12[self.order[g]], self.slope_mantissa[g],
                                 self.slope_shift[g]))
            self.gains[g] = saturate(gain, self.min_mantissa[g], self.max_mantissa[g])

    def reset(self, measurement=0):
        """Automatic mode, empty integral, no history; the fuzzy deltas at the centre."""
        self.auto = True
        self.started = False
        self.last_error = 0
        self.error = 0
        self.delta = 0
        self.integral_q12 = 0
        self.p_q12 = 0
        self.d_q12 = 0
        self.last_measurement = saturate(measurement, -INPUT_LIMIT, INPUT_LIMIT)
        self.output = saturate(0, self.out_min, self.out_max)
        for j in range(len(self.offsets_q12)):
            self.offsets_q12[j] = 0
        self._retune()

    def set_manual(self, output):
        """Hold `output` (clamped); update() returns it and tracks the measurement."""
        self.auto = False
        self.output = saturate(output, self.out_min, self.out_max)

    def set_auto(self, setpoint, measurement):
        """Bumpless manual -> auto: the integral takes what P leaves of the held output."""
        setpoint = saturate(setpoint, -INPUT_LIMIT, INPUT_LIMIT)
        measurement = saturate(measurement, -INPUT_LIMIT, INPUT_LIMIT)
        self.error = saturate(setpoint - measurement, -ERROR_LIMIT, ERROR_LIMIT)
        self.last_error = self.error
        self.started = True
        self.last_measurement = measurement
        self.delta = 0
        self.d_q12 = 0
        self.p_q12 = scaled_term_q12(self.gains[0], self.error, self.term_shifts[0])
        self.integral_q12 = saturate((self.output << TERM_FRACTION_BITS) - self.p_q12,
                                     self.integral_min_q12, self.integral_max_q12)
        self.auto = True

    def update(self, setpoint, measurement):
        """One step; returns the PWM, within [out_min, out_max]."""
        setpoint = saturate(setpoint, -INPUT_LIMIT, INPUT_LIMIT)
        measurement = saturate(measurement, -INPUT_LIMIT, INPUT_LIMIT)
        error = saturate(setpoint - measurement, -ERROR_LIMIT, ERROR_LIMIT)
        change = 0
        if self.started:
            change = saturate(error - self.last_error, -ERROR_LIMIT, ERROR_LIMIT)
        self.started = True
        self.last_error = error
        delta = saturate(measurement - self.last_measurement, -ERROR_LIMIT, ERROR_LIMIT)
        self.last_measurement = measurement
        self.delta = delta
        if not self.auto:
            return self.output
        self.error = error
        # Fuzzify: positions on the E and EC sets.
        limit = self.input_limit[0]
        ye = self.zero_q12[0] + _mul_shift(saturate(error, -limit, limit),
                                           self.input_mantissa[0], self.input_shift[0])
        limit = self.input_limit[1]
        yec = self.zero_q12[1] + _mul_shift(saturate(change, -limit, limit),
                                            self.input_mantissa[1], self.input_shift[1])
        self.centroid.evaluate_q12(ye, yec, self.offsets_q12)
        self._retune()
        gains = self.gains
        shifts = self.term_shifts
        p_q12 = scaled_term_q12(gains[0], error, shifts[0])
        d_q12 = -scaled_term_q12(gains[2], delta, shifts[2])
        increment_q12 = scaled_term_q12(gains[1], error, shifts[1])
        # Anti-windup: PIDFixed's rule, the same function.
        integral_q12 = integrate_q12(self, self.integral_q12, increment_q12, p_q12 + d_q12)
        self.integral_q12 = integral_q12
        self.p_q12 = p_q12
        self.d_q12 = d_q12
        self.output = saturate(shr_round(p_q12 + integral_q12 + d_q12, TERM_FRACTION_BITS),
                               self.out_min, self.out_max)
        return self.output

    def gain_value(self, g):
        """The gain g in use, as a float per sample (tests, telemetry)."""
        return self.gains[g] / (1 << self.exponents[g])


def seed_fuzzy_pid_uno(axis="forward", pwm_limit=255, error_max_ticks=SEED_ERROR_MAX_TICKS,
                       error_step_max_ticks=SEED_ERROR_STEP_MAX_TICKS):
    """The built-in seed-fuzzy-pid controller for one axis on the Uno's path:
    the seed's gains as the base, FuzzyTuning.around's ranges."""
    gains = seed_gains(axis)
    tuning = FuzzyTuning.around(gains, error_max_ticks, error_step_max_ticks)
    return FuzzyPIDUno(gains, tuning, -pwm_limit, pwm_limit)
