"""Discrete PID controllers: `PID` (float) and `PIDFixed` (integers only).

Both have one face, in the style of simple-pid: `tunings` (kp, ki, kd) and
set_tunings(kp, ki, kd, bumpless), `components` (P, I, D of the last step),
update(setpoint, measurement), reset, set_manual, set_auto and `direction`.
The number format is the only difference: PID takes floats with per-second
gains and has its terms in output units; PIDFixed takes ints with Q16.16
per-sample gains and has its terms in Q12 output units.

Both run at a fixed rate: one update() is one step of dt, which is passed in
(no clock reads). They carry the refinements of Brett Beauregard's "Improving
the Beginner's PID", each marked below by its name in a comment:
    derivative on measurement, integral as a sum of ki*e*dt, output limits with
    anti-windup (integral clamp + conditional integration), derivative filter,
    bumpless manual -> auto, controller direction, bumpless gain change.

Anti-windup, exactly: the integral is clamped to [out_min, out_max] (widened
to include 0), and a step never integrates further into saturation than the
output limit needs (the new integral is at most max(old integral,
out_max - P - D), symmetrically at out_min). So after any time at a limit,
once the error changes sign the integral and the P term both pull back at
once: with a constant measurement the very first such step leaves the limit
(float; the fixed-point bound is in tests/test_pid_fixed.py).

PIDFixed's number format (the C++ firmware copies it operation for operation)
---------------------------------------------------------------------------
    error, measurement delta   plain ints (e.g. encoder ticks). The error is
                               saturated to +-ERROR_LIMIT (2**14), the
                               per-step measurement delta to +-DELTA_LIMIT
                               (2**10 - 1); inputs to +-INPUT_LIMIT (2**29 - 1).
    filtered delta  _q4        the low-pass filtered measurement delta, 4
                               fraction bits, so |value| < 2**14; its rounding
                               remainder (_q19, |r| <= 2**14) is fed back.
    gains  _q16                Q16.16 per sample: kp_q16 = Kp * 2**16,
                               ki_q16 = Ki*dt * 2**16, kd_q16 = Kd/dt * 2**16,
                               saturated to +-GAIN_LIMIT_Q16 (2**29 - 1).
    gain mantissas             inside, each gain is block floating point:
                               gain_q16 ~= mantissa * 2**exponent with
                               |mantissa| < 2**15, so mantissa * signal
                               < 2**15 * 2**14 = 2**29. Renormalised in
                               set_tunings (smallest exponent >= 0 that
                               fits: gains below 0.5 are exact, larger ones
                               keep 15 significant bits).
    terms, integral  _q12      P, I, D and the integral in output units * 2**12.
                               Q12 rather than Q8 because the integral adds a
                               rounded increment every step: at Q8 the seed's
                               forward loop drifted ~2 output units from the
                               float PID over 2000 steps, at Q12 it stays
                               within 0.5 + a few 1/4096.
                               Terms saturate at +-TERM_LIMIT_Q12 (2**28, i.e.
                               2**16 output units); the integral at
                               [min(out_min, 0), max(out_max, 0)] * 2**12;
                               output limits must lie within +-OUTPUT_LIMIT
                               (2**16), so P + I + D < 3 * 2**28 < 2**30.
    filter alpha  _q15         d_filter_alpha_q15 = dt / (tau + dt) * 2**15;
                               ONE_Q15 means no filter.
    output                     shr_round(P + I + D, 12), saturated to the limits.
Rounding is half away from zero (shared/fixed.py shr_round); a left shift of a
negative value is written as a multiplication by a power of two, which is what
C++ must do too. Every intermediate stays within +-2**30 (checked by a tracing
test), so MicroPython keeps them small ints and update() allocates nothing.
"""
from shared.errors import AlexError, ConfigError
from shared.fixed import ONE_Q15, saturate, shr_round, to_fixed

ERROR_LIMIT = 1 << 14
DELTA_LIMIT = (1 << 10) - 1
INPUT_LIMIT = (1 << 29) - 1
DELTA_FRACTION_BITS = 4
GAIN_LIMIT_Q16 = (1 << 29) - 1
MANTISSA_LIMIT = 1 << 15
TERM_LIMIT_Q12 = 1 << 28
OUTPUT_LIMIT = 1 << 16
OUTPUT_FRACTION_BITS = 12
ONE_OUTPUT_Q12 = 1 << OUTPUT_FRACTION_BITS


# The float PID's bounds. Every number that enters is checked against them,
# and they keep every intermediate finite (no inf, so no inf - inf or 0 * inf
# NaN): a rate is at most 2 * 1e100 / 1e-100, a term at most 1e100 * 2e200,
# a sum of terms and limits stays below 1e301. A comparison with NaN is False,
# so each check refuses NaN as well as inf.
FLOAT_INPUT_LIMIT = 1e100       # setpoint, measurement, manual output
FLOAT_GAIN_LIMIT = 1e100        # |kp|, |ki|, |kd|
FLOAT_DT_MIN_S = 1e-100
FLOAT_TIME_LIMIT_S = 1e100      # dt_s, d_filter_tau_s
FLOAT_OUTPUT_LIMIT = 1e300      # |out_min|, |out_max|


class PIDInputError(AlexError):
    """A setpoint or measurement that is not a finite number."""


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_number(value, what, low, high, error=ConfigError):
    """Refuses anything but a number in [low, high] (NaN and inf included)."""
    if not (_is_number(value) and low <= value <= high):
        raise error("%s must be a finite number from %g to %g, got %r" % (what, low, high, value))


def _check_gains(kp, ki, kd, who="PID"):
    _check_number(kp, who + " kp", -FLOAT_GAIN_LIMIT, FLOAT_GAIN_LIMIT)
    _check_number(ki, who + " ki", -FLOAT_GAIN_LIMIT, FLOAT_GAIN_LIMIT)
    _check_number(kd, who + " kd", -FLOAT_GAIN_LIMIT, FLOAT_GAIN_LIMIT)


def _check_timing(dt_s, d_filter_tau_s, who="PID"):
    _check_number(dt_s, who + " dt_s", FLOAT_DT_MIN_S, FLOAT_TIME_LIMIT_S)
    _check_number(d_filter_tau_s, who + " d_filter_tau_s", 0.0, FLOAT_TIME_LIMIT_S)


def check_inputs(setpoint, measurement):
    """Refuses a setpoint or measurement that is not a finite number (within
    +-FLOAT_INPUT_LIMIT) before anything changes."""
    if not (_is_number(setpoint) and _is_number(measurement)
            and -FLOAT_INPUT_LIMIT < setpoint < FLOAT_INPUT_LIMIT
            and -FLOAT_INPUT_LIMIT < measurement < FLOAT_INPUT_LIMIT):
        raise PIDInputError("PID setpoint and measurement must be finite numbers within "
                            "+-%g, got %r and %r" % (FLOAT_INPUT_LIMIT, setpoint, measurement))


def _is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


def check_int_inputs(setpoint, measurement, who="PIDFixed"):
    """The integer path takes ints (encoder ticks), never a float: a float would
    end in a bare TypeError deep in a shift, or lose its fraction silently."""
    if not (_is_int(setpoint) and _is_int(measurement)):
        raise PIDInputError("%s setpoint and measurement must be whole numbers (int), got %r "
                            "and %r: round them first, or use the float PID" % (
                                who, setpoint, measurement))


def _check_limits(out_min, out_max, limit=FLOAT_OUTPUT_LIMIT):
    _check_number(out_min, "PID out_min", -limit, limit)
    _check_number(out_max, "PID out_max", -limit, limit)
    if not out_min < out_max:
        raise ConfigError("PID output limits need out_min < out_max, got %r and %r"
                          % (out_min, out_max))


class PID:
    """A float PID with gains in per-second units (ki in 1/s, kd in s)."""

    def __init__(self, kp, ki, kd, dt_s, out_min, out_max, d_filter_tau_s=0.0,
                 reverse=False):
        _check_timing(dt_s, d_filter_tau_s)
        _check_limits(out_min, out_max)
        _check_gains(kp, ki, kd)
        self.dt_s = dt_s
        self.out_min = out_min
        self.out_max = out_max
        # The integral never holds more than it takes to reach a limit from
        # zero; zero stays inside, so a range like [50, 255] adds no bias.
        self.integral_min = min(out_min, 0.0)
        self.integral_max = max(out_max, 0.0)
        self.d_filter_tau_s = d_filter_tau_s
        # Derivative filter: first-order low-pass, backward Euler; tau 0 = off.
        self.d_filter_alpha = dt_s / (d_filter_tau_s + dt_s)
        # Controller direction: reverse acting (more output lowers the
        # measurement) flips the sign of the error instead of the gains.
        self.direction = -1.0 if reverse else 1.0
        self.kp = kp
        self.ki = ki
        self.kd = kd
        self.reset()

    @classmethod
    def from_per_sample_gains(cls, kp, ki_per_sample, kd_per_sample, dt_s, out_min,
                              out_max, d_filter_tau_s=0.0, reverse=False):
        """Arduino-style gains, one term per loop iteration (u = kp*e +
        ki*sum(e) + kd*(e - e_prev), here with the derivative on measurement),
        as in the seed's §2.5.2 tuning tables, turned into per-second units."""
        _check_timing(dt_s, d_filter_tau_s)
        _check_gains(kp, ki_per_sample, kd_per_sample, "PID per-sample")
        return cls(kp, ki_per_sample / dt_s, kd_per_sample * dt_s, dt_s, out_min,
                   out_max, d_filter_tau_s, reverse)

    def reset(self, measurement=0.0):
        """Back to automatic mode with an empty integral and no derivative history."""
        _check_number(measurement, "PID reset measurement", -FLOAT_INPUT_LIMIT, FLOAT_INPUT_LIMIT,
                      PIDInputError)
        self.auto = True
        self.integral = 0.0
        self.p_term = 0.0
        self.d_term = 0.0
        self.error = 0.0
        self.rate = 0.0              # filtered d(measurement)/dt, direction applied
        self.last_measurement = measurement
        self.output = saturate(0.0, self.out_min, self.out_max)

    @property
    def i_term(self):
        return self.integral

    @property
    def tunings(self):
        """(kp, ki, kd), per-second units."""
        return (self.kp, self.ki, self.kd)

    @tunings.setter
    def tunings(self, gains):
        self.set_tunings(gains[0], gains[1], gains[2])

    @property
    def components(self):
        """(P, I, D) of the last step, in output units."""
        return (self.p_term, self.integral, self.d_term)

    def set_tunings(self, kp, ki, kd, bumpless=False):
        """New gains from the next step on. The integral already holds ki*e*dt
        sums, so a ki change never bumps. With bumpless=True (an operator's edit)
        the kp and kd change is folded into the integral as well, so the last
        output is unchanged; the fuzzy-PID's every-step retuning must not do this."""
        _check_gains(kp, ki, kd)
        if bumpless and self.auto:
            new_p = kp * self.error
            new_d = -kd * self.rate
            self.integral = saturate(self.integral + (self.p_term - new_p)
                                     + (self.d_term - new_d), self.integral_min,
                                     self.integral_max)
            self.p_term = new_p
            self.d_term = new_d
        self.kp = kp
        self.ki = ki
        self.kd = kd

    def set_manual(self, output):
        """Hold `output` (clamped); update() returns it and tracks the measurement."""
        _check_number(output, "PID manual output", -FLOAT_INPUT_LIMIT, FLOAT_INPUT_LIMIT,
                      PIDInputError)
        self.auto = False
        self.output = saturate(output, self.out_min, self.out_max)

    def set_auto(self, setpoint, measurement):
        """Bumpless manual -> auto: the integral takes what the P term leaves of
        the held output, so the first automatic step starts where manual ended."""
        check_inputs(setpoint, measurement)
        self.error = self.direction * (setpoint - measurement)
        self.last_measurement = measurement
        # The derivative restarts from rest: a rate seen in manual would be a kick.
        self.rate = 0.0
        self.d_term = 0.0
        self.p_term = self.kp * self.error
        self.integral = saturate(self.output - self.p_term, self.integral_min,
                                 self.integral_max)
        self.auto = True

    def update(self, setpoint, measurement):
        """One step of dt_s; returns the output, within [out_min, out_max]."""
        # A NaN would stay in the filter and the integral for good: refuse it
        # before anything changes (the comparison is False for NaN and inf).
        if not (-FLOAT_INPUT_LIMIT < setpoint < FLOAT_INPUT_LIMIT
                and -FLOAT_INPUT_LIMIT < measurement < FLOAT_INPUT_LIMIT):
            check_inputs(setpoint, measurement)
        # Derivative on measurement: d(error)/dt = -d(measurement)/dt except at a
        # setpoint step, where the error's derivative would be a spike (a kick).
        raw_rate = self.direction * (measurement - self.last_measurement) / self.dt_s
        self.last_measurement = measurement
        self.rate += self.d_filter_alpha * (raw_rate - self.rate)
        if not self.auto:
            return self.output
        error = self.direction * (setpoint - measurement)
        self.error = error
        p_term = self.kp * error
        d_term = -self.kd * self.rate
        # Integral as a sum of ki*e*dt: a new ki weights only new errors.
        increment = self.ki * error * self.dt_s
        integral = self.integral
        # Anti-windup, conditional integration: never integrate further into
        # saturation than the limit needs ...
        if increment > 0:
            ceiling = max(integral, self.out_max - p_term - d_term)
            integral = min(integral + increment, ceiling)
        elif increment < 0:
            floor = min(integral, self.out_min - p_term - d_term)
            integral = max(integral + increment, floor)
        # ... and clamp it (to the output range, widened to include zero), so it
        # never holds more than one full swing of the output.
        self.integral = saturate(integral, self.integral_min, self.integral_max)
        self.p_term = p_term
        self.d_term = d_term
        self.output = saturate(p_term + self.integral + d_term, self.out_min, self.out_max)
        return self.output


def integrate_q12(limits, integral_q12, increment_q12, p_plus_d_q12):
    """integrate_within in Q12, with limits.out_min_q12, out_max_q12,
    integral_min_q12 and integral_max_q12 (PIDFixed's)."""
    return integrate_within(integral_q12, increment_q12, p_plus_d_q12, limits.out_min_q12,
                            limits.out_max_q12, limits.integral_min_q12, limits.integral_max_q12)


def integrate_within(integral, increment, p_plus_d, out_min, out_max, integral_min,
                     integral_max):
    """The integral after one increment, with the anti-windup of PID.update:
    never integrate further into saturation than the output limit needs, then
    clamp to the output range (widened to include 0). Any one fixed-point
    format for every argument. Shared by PIDFixed and the Uno's PID
    (shared/pid_uno.py)."""
    if increment > 0:
        ceiling = out_max - p_plus_d
        if ceiling < integral:
            ceiling = integral
        integral = integral + increment
        if integral > ceiling:
            integral = ceiling
    elif increment < 0:
        floor = out_min - p_plus_d
        if floor > integral:
            floor = integral
        integral = integral + increment
        if integral < floor:
            integral = floor
    return saturate(integral, integral_min, integral_max)


def _shift_round(value, shift):
    """value / 2**shift, half away from zero; shift 0 is allowed."""
    if shift == 0:
        return value
    return shr_round(value, shift)


def _gain_exponent(gain_q16):
    """The smallest e >= 0 with |round(gain_q16 / 2**e)| < MANTISSA_LIMIT."""
    magnitude = gain_q16 if gain_q16 >= 0 else -gain_q16
    exponent = 0
    while _shift_round(magnitude, exponent) >= MANTISSA_LIMIT:
        exponent += 1
    return exponent


def scaled_term(mantissa, signal, right_shift, limit):
    """mantissa * signal / 2**right_shift, rounded, saturated to +-limit. A
    negative right_shift is a left shift, done as a multiplication after a
    pre-limit that keeps the product within range. Shared by PIDFixed (Q12
    terms) and the Uno's PID (shared/pid_uno.py, Q16 terms)."""
    product = mantissa * signal                  # < 2**15 * 2**14
    if right_shift > 0:
        value = shr_round(product, right_shift)
    elif right_shift == 0:
        value = product
    else:
        left_shift = -right_shift
        pre_limit = limit >> left_shift
        value = saturate(product, -pre_limit, pre_limit) * (1 << left_shift)
    return saturate(value, -limit, limit)


def _scaled_term_q12(mantissa, right_shift, signal):
    """PIDFixed's term in Q12 output units."""
    return scaled_term(mantissa, signal, right_shift, TERM_LIMIT_Q12)


class PIDFixed:
    """The integer PID: integer setpoint and measurement in, integer output out.
    update() and set_tunings() allocate nothing (checked under MicroPython)."""

    def __init__(self, kp_q16, ki_q16, kd_q16, out_min, out_max,
                 d_filter_alpha_q15=ONE_Q15, reverse=False):
        if not (_is_int(out_min) and _is_int(out_max) and _is_int(d_filter_alpha_q15)):
            raise ConfigError("PIDFixed output limits and d_filter_alpha_q15 must be whole "
                              "numbers (int), got %r, %r and %r"
                              % (out_min, out_max, d_filter_alpha_q15))
        _check_limits(out_min, out_max)
        if out_min < -OUTPUT_LIMIT or out_max > OUTPUT_LIMIT:
            raise ConfigError("PIDFixed output limits must lie within +-%d, got %r and %r"
                              % (OUTPUT_LIMIT, out_min, out_max))
        if not 0 < d_filter_alpha_q15 <= ONE_Q15:
            raise ConfigError("PIDFixed d_filter_alpha_q15 must be in 1..%d, got %r"
                              % (ONE_Q15, d_filter_alpha_q15))
        self.out_min = out_min
        self.out_max = out_max
        self.out_min_q12 = out_min * ONE_OUTPUT_Q12
        self.out_max_q12 = out_max * ONE_OUTPUT_Q12
        self.integral_min_q12 = min(out_min, 0) * ONE_OUTPUT_Q12
        self.integral_max_q12 = max(out_max, 0) * ONE_OUTPUT_Q12
        self.d_filter_alpha_q15 = d_filter_alpha_q15
        self.direction = -1 if reverse else 1
        # Every attribute exists before the first step, so a step only
        # rebinds attributes and never grows the instance's table.
        self.kp_q16 = self.ki_q16 = self.kd_q16 = 0
        self.kp_mantissa = self.ki_mantissa = self.kd_mantissa = 0
        self.kp_shift = self.ki_shift = self.kd_shift = 0
        self.set_tunings(kp_q16, ki_q16, kd_q16)
        self.reset()

    @classmethod
    def from_float(cls, kp, ki, kd, dt_s, out_min, out_max, d_filter_tau_s=0.0,
                   reverse=False):
        """Per-second gains as for PID, converted once at configuration time."""
        _check_timing(dt_s, d_filter_tau_s, "PIDFixed")
        _check_gains(kp, ki, kd, "PIDFixed")
        alpha_q15 = max(1, to_fixed(dt_s / (d_filter_tau_s + dt_s), 15))
        return cls(to_fixed(kp, 16), to_fixed(ki * dt_s, 16), to_fixed(kd / dt_s, 16),
                   out_min, out_max, alpha_q15, reverse)

    @classmethod
    def from_per_sample_gains(cls, kp, ki_per_sample, kd_per_sample, out_min, out_max,
                              d_filter_alpha_q15=ONE_Q15, reverse=False):
        """The seed's Arduino gains (its §2.5.2 tuning tables) are already per sample."""
        _check_gains(kp, ki_per_sample, kd_per_sample, "PIDFixed")
        return cls(to_fixed(kp, 16), to_fixed(ki_per_sample, 16), to_fixed(kd_per_sample, 16),
                   out_min, out_max, d_filter_alpha_q15, reverse)

    def reset(self, measurement=0):
        """Back to automatic mode with an empty integral and no derivative history."""
        if not _is_int(measurement):
            raise PIDInputError("PIDFixed reset measurement must be a whole number (int), got %r"
                                % (measurement,))
        self.auto = True
        self.integral_q12 = 0
        self.p_q12 = 0
        self.d_q12 = 0
        self.error = 0
        self.delta_q4 = 0            # filtered measurement delta, direction applied
        self.delta_residual_q19 = 0  # the filter's rounding remainder, 2**-15 LSB
        self.last_measurement = saturate(measurement, -INPUT_LIMIT, INPUT_LIMIT)
        self.output = saturate(0, self.out_min, self.out_max)

    @property
    def tunings(self):
        """(kp_q16, ki_q16, kd_q16), Q16.16 per sample (as set, before the
        mantissas: shared.drive.controllers.applied_gains_q16 gives those)."""
        return (self.kp_q16, self.ki_q16, self.kd_q16)

    @tunings.setter
    def tunings(self, gains_q16):
        self.set_tunings(gains_q16[0], gains_q16[1], gains_q16[2])

    @property
    def components(self):
        """(P, I, D) of the last step, in Q12 output units."""
        return (self.p_q12, self.integral_q12, self.d_q12)

    def set_tunings(self, kp_q16, ki_q16, kd_q16, bumpless=False):
        """New gains from the next step on; see PID.set_tunings for bumpless."""
        if not (_is_int(kp_q16) and _is_int(ki_q16) and _is_int(kd_q16)):
            raise ConfigError("PIDFixed Q16 gains must be whole numbers (int), got %r, %r and %r: "
                              "use PIDFixed.from_float for float gains" % (kp_q16, ki_q16, kd_q16))
        kp_q16 = saturate(kp_q16, -GAIN_LIMIT_Q16, GAIN_LIMIT_Q16)
        ki_q16 = saturate(ki_q16, -GAIN_LIMIT_Q16, GAIN_LIMIT_Q16)
        kd_q16 = saturate(kd_q16, -GAIN_LIMIT_Q16, GAIN_LIMIT_Q16)
        self.kp_q16 = kp_q16
        self.ki_q16 = ki_q16
        self.kd_q16 = kd_q16
        # Block floating point: a Q16 gain times a 15-bit signal would pass
        # 2**30, so each gain keeps 15 significant bits and an exponent.
        exponent = _gain_exponent(kp_q16)
        self.kp_mantissa = _shift_round(kp_q16, exponent)
        self.kp_shift = 16 - OUTPUT_FRACTION_BITS - exponent
        exponent = _gain_exponent(ki_q16)
        self.ki_mantissa = _shift_round(ki_q16, exponent)
        self.ki_shift = 16 - OUTPUT_FRACTION_BITS - exponent
        exponent = _gain_exponent(kd_q16)
        self.kd_mantissa = _shift_round(kd_q16, exponent)
        self.kd_shift = 16 + DELTA_FRACTION_BITS - OUTPUT_FRACTION_BITS - exponent
        if bumpless and self.auto:
            new_p_q12 = _scaled_term_q12(self.kp_mantissa, self.kp_shift, self.error)
            new_d_q12 = -_scaled_term_q12(self.kd_mantissa, self.kd_shift, self.delta_q4)
            # Two saturated steps: the sum of both changes could pass 2**30.
            integral_q12 = saturate(self.integral_q12 + (self.p_q12 - new_p_q12),
                                   self.integral_min_q12, self.integral_max_q12)
            integral_q12 = saturate(integral_q12 + (self.d_q12 - new_d_q12),
                                   self.integral_min_q12, self.integral_max_q12)
            self.integral_q12 = integral_q12
            self.p_q12 = new_p_q12
            self.d_q12 = new_d_q12

    def set_manual(self, output):
        """Hold `output` (clamped); update() returns it and tracks the measurement."""
        if not _is_int(output):
            raise PIDInputError("PIDFixed manual output must be a whole number (int), got %r"
                                % (output,))
        self.auto = False
        self.output = saturate(output, self.out_min, self.out_max)

    def set_auto(self, setpoint, measurement):
        """Bumpless manual -> auto, as PID.set_auto."""
        check_int_inputs(setpoint, measurement)
        setpoint = saturate(setpoint, -INPUT_LIMIT, INPUT_LIMIT)
        measurement = saturate(measurement, -INPUT_LIMIT, INPUT_LIMIT)
        self.error = saturate(self.direction * (setpoint - measurement),
                              -ERROR_LIMIT, ERROR_LIMIT)
        self.last_measurement = measurement
        self.delta_q4 = 0
        self.delta_residual_q19 = 0
        self.d_q12 = 0
        self.p_q12 = _scaled_term_q12(self.kp_mantissa, self.kp_shift, self.error)
        held_q12 = self.output * ONE_OUTPUT_Q12
        self.integral_q12 = saturate(held_q12 - self.p_q12, self.integral_min_q12,
                                    self.integral_max_q12)
        self.auto = True

    def update(self, setpoint, measurement):
        """One step; returns the integer output, within [out_min, out_max]."""
        if not (isinstance(setpoint, int) and isinstance(measurement, int)):
            check_int_inputs(setpoint, measurement)
        setpoint = saturate(setpoint, -INPUT_LIMIT, INPUT_LIMIT)
        measurement = saturate(measurement, -INPUT_LIMIT, INPUT_LIMIT)
        # Derivative on measurement (no kick on a setpoint step), low-pass filtered.
        delta = saturate(self.direction * (measurement - self.last_measurement),
                         -DELTA_LIMIT, DELTA_LIMIT)
        self.last_measurement = measurement
        delta_q4 = delta * (1 << DELTA_FRACTION_BITS)
        alpha_q15 = self.d_filter_alpha_q15
        if alpha_q15 == ONE_Q15:
            self.delta_q4 = delta_q4
        else:
            # Error feedback: each step's rounding remainder is carried into the
            # next, so the filter has no dead band and stays within 1 LSB of
            # the float filter for any alpha (without it: 0.5 / alpha LSB).
            # |difference| < 2**15 - 31 and alpha < 2**15 keep this below 2**30.
            difference_q4 = delta_q4 - self.delta_q4
            step_q19 = difference_q4 * alpha_q15 + self.delta_residual_q19
            step_q4 = shr_round(step_q19, 15)
            self.delta_residual_q19 = step_q19 - step_q4 * ONE_Q15
            self.delta_q4 = self.delta_q4 + step_q4
        if not self.auto:
            return self.output
        error = saturate(self.direction * (setpoint - measurement), -ERROR_LIMIT, ERROR_LIMIT)
        self.error = error
        p_q12 = _scaled_term_q12(self.kp_mantissa, self.kp_shift, error)
        d_q12 = -_scaled_term_q12(self.kd_mantissa, self.kd_shift, self.delta_q4)
        # Integral as a sum of ki*e*dt, with the anti-windup of PID.update.
        increment_q12 = _scaled_term_q12(self.ki_mantissa, self.ki_shift, error)
        integral_q12 = integrate_q12(self, self.integral_q12, increment_q12, p_q12 + d_q12)
        self.integral_q12 = integral_q12
        self.p_q12 = p_q12
        self.d_q12 = d_q12
        total_q12 = p_q12 + integral_q12 + d_q12
        self.output = saturate(shr_round(total_q12, OUTPUT_FRACTION_BITS),
                               self.out_min, self.out_max)
        return self.output
