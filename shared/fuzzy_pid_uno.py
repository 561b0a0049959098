"""The Uno's fuzzy self-tuning PID: the control law of FuzzyPIDFixed
(shared/fuzzy_pid.py) on the Uno's fixed-point PID (shared/pid_uno.py), with
the closed-form centroid (shared/fuzzy/uniform.py): no division and no
variable shift in a step, int16 wherever the ranges allow. docs/fuzzy.md
("The Uno's integer path") gives the formats and the error bound.

The configuration is the wire's (SET_GAINS, Q16.16 per control tick), turned
into mantissas at binary points fixed in advance, so the firmware's shifts are
compile-time constants and SET_GAINS changes only mantissas:
    base_m[g]   = the gain at GAIN_FRACTION_BITS[g] (pid_uno.mantissa_from_q16)
    slope_m[g]  = its scale (gain change per unit of dK) in the same format
    min_m, max_m = base -+ REACH * scale, within [0, 2**15 - 1]: a tuned gain
                  never leaves the reach of the dK universe, nor goes below 0
    input_m[k]  = ke (kec) / h * 4096, a whole number: round(ke_q16 / 16)
With `fuzzy` off the PID runs on the base gains; switching it on or off, or a
new configuration, is bumpless.

Per step (C types of the firmware port in brackets):
    error, delta: PIDUno.measure                                         [int16]
    change = sat(error - last error, +-ERROR_LIMIT), 0 on the first step [int16]
    y_q12 = sat(zero_q12 + sat(error, +-limit) * input_m, 0, (N-1)*4096)
                                              the position on E's sets [int16]
    offsets_q12 = UniformCentroid(y_e, y_ec): dK's offset from its range's
                  midpoint, Q12 of the output's step                  [int16]
    gain_m = sat(base_m + mid_m + round(offset * slope_m / 4096), min_m, max_m)
and PIDUno.step with those gains.
"""
from shared.errors import ConfigError
from shared.fixed import saturate, shr_round, to_fixed
from shared.fuzzy.uniform import ONE_Q12, UniformCentroid
from shared.fuzzy_pid import GAIN_NAMES, SEED_ERROR_MAX_TICKS, SEED_ERROR_STEP_MAX_TICKS, \
    FuzzyTuning, _output_order, seed_gains
from shared.fuzzy_pid_rules import build_seed_system
from shared.pid_uno import (ERROR_LIMIT, GAIN_FRACTION_BITS, GAIN_MAX_Q16, MANTISSA_LIMIT,
                            Q16_FRACTION_BITS, PIDUno, mantissa_from_q16, q16_from_mantissa)

# ke and kec: one tick of error moves the position by ke / h * 4096 Q12 steps,
# held as a whole number (no shift in a step): round(ke_q16 / 16), so ke (and
# kec) lie in 1/8192 .. 7.9998 per tick, in steps of 1/4096.
INPUT_FRACTION_BITS = 0
INPUT_Q16_MIN = 8                               # round(8 / 16) = 1
INPUT_Q16_MAX = MANTISSA_LIMIT << 4             # 524272
SLOPE_FRACTION_BITS = 12                        # offsets are Q12 of the output's step


class FuzzyPIDUno(PIDUno):
    """The Uno's fuzzy-PID: int setpoint and measurement (ticks) in, int PWM out.

    configure_q16(gains_q16, ke_q16, kec_q16, scales_q16, fuzzy) sets it up
    from the wire's values; system is a uniform system with outputs dKp, dKi
    and dKd (the seed's Tab 3.1-3.3 by default).
    """

    def __init__(self, out_min, out_max, system=None):
        self.system = system or build_seed_system()
        self.order = _output_order(self.system)
        self.centroid = UniformCentroid(self.system)
        # Inputs: y_q12 = zero_q12 + e * (k / h) * 4096, clipped to the sets.
        self.zero_q12 = [0, 0]
        for index in range(2):
            var = self.system.inputs[index]
            zero_q12 = to_fixed(-var.low / self.centroid.input_steps[index], 12)
            if not 0 <= zero_q12 <= self.centroid.position_max_q12[index]:
                raise ConfigError(f"fuzzy-PID input '{var.name}': the Uno path needs 0 "
                                  f"inside [{var.low:g}, {var.high:g}]")
            self.zero_q12[index] = zero_q12
        # Each gain's reach: the largest |dK| of its universe, in steps.
        self.reach_steps = [0, 0, 0]
        for g in range(3):
            j = self.order[g]
            var = self.system.outputs[j]
            self.reach_steps[g] = to_fixed(max(abs(var.low), abs(var.high))
                                           / self.centroid.output_steps[j], 0)
        self.fuzzy = True
        self.base_m = [0, 0, 0]
        self.min_m = [0, 0, 0]
        self.max_m = [0, 0, 0]
        self.slope_m = [0, 0, 0]
        self.mid_m = [0, 0, 0]
        self.input_m = [1, 1]
        self.input_limit = [ERROR_LIMIT, ERROR_LIMIT]
        self.offsets_q12 = [0] * len(self.system.outputs)
        self.last_error = 0
        self.started = False
        PIDUno.__init__(self, out_min, out_max)

    # -- configuration ----------------------------------------------------------
    def configure_q16(self, gains_q16, ke_q16, kec_q16, scales_q16, fuzzy=True,
                      bumpless=False):
        """The wire's gains (kp, ki, kd), quantisation factors and scales, all
        Q16.16 per control tick. Raises ConfigError, changing nothing, for a
        value outside the ranges the Uno's formats hold (SET_GAINS's ranges)."""
        for g in range(3):
            for what, value in (("", gains_q16[g]), (" scale", scales_q16[g])):
                if not (isinstance(value, int) and 0 <= value <= GAIN_MAX_Q16[g]):
                    raise ConfigError(f"{GAIN_NAMES[g]}{what} {value!r} (Q16) is outside "
                                      f"0..{GAIN_MAX_Q16[g]}, what the Uno's "
                                      f"{GAIN_FRACTION_BITS[g]}-bit binary point holds")
        input_m = [0, 0]
        limits = [0, 0]
        for index, k_q16 in enumerate((ke_q16, kec_q16)):
            if not (isinstance(k_q16, int) and INPUT_Q16_MIN <= k_q16 <= INPUT_Q16_MAX):
                raise ConfigError(f"fuzzy {('ke', 'kec')[index]} {k_q16!r} (Q16) is outside "
                                  f"{INPUT_Q16_MIN}..{INPUT_Q16_MAX}")
            h = self.centroid.input_steps[index]
            if h == 1:
                mantissa = shr_round(k_q16, Q16_FRACTION_BITS - 12 + INPUT_FRACTION_BITS)
            else:
                mantissa = to_fixed(k_q16 / (1 << Q16_FRACTION_BITS) / h * ONE_Q12,
                                    INPUT_FRACTION_BITS)
            if not 1 <= mantissa <= MANTISSA_LIMIT:
                raise ConfigError(f"fuzzy {('ke', 'kec')[index]} {k_q16!r} (Q16) does not fit "
                                  f"the Uno path for an input step of {h:g}")
            input_m[index] = mantissa
            # Beyond this error the position is clipped anyway.
            zero = self.zero_q12[index]
            reach = max(zero, self.centroid.position_max_q12[index] - zero)
            limits[index] = min(ERROR_LIMIT,
                                ((reach + 1) << INPUT_FRACTION_BITS) // mantissa + 1)
        base_m = [0, 0, 0]
        slope_m = [0, 0, 0]
        mid_m = [0, 0, 0]
        for g in range(3):
            base_m[g] = mantissa_from_q16(gains_q16[g], g)
            j = self.order[g]
            var = self.system.outputs[j]
            h = self.centroid.output_steps[j]
            if h == 1:
                slope_m[g] = mantissa_from_q16(scales_q16[g], g)
            else:
                slope_m[g] = to_fixed(scales_q16[g] / (1 << Q16_FRACTION_BITS) * h,
                                      GAIN_FRACTION_BITS[g])
            if var.low + var.high != 0:
                mid_m[g] = to_fixed(scales_q16[g] / (1 << Q16_FRACTION_BITS)
                                    * (var.low + var.high) / 2, GAIN_FRACTION_BITS[g])
            if not -MANTISSA_LIMIT <= slope_m[g] <= MANTISSA_LIMIT \
                    or not -MANTISSA_LIMIT <= mid_m[g] <= MANTISSA_LIMIT:
                raise ConfigError(f"{GAIN_NAMES[g]} scale {scales_q16[g]!r} (Q16) does not "
                                  f"fit the Uno path for this system's {var.name} universe")
        # Nothing can fail from here on.
        for g in range(3):
            reach = self.reach_steps[g] * (slope_m[g] if slope_m[g] >= 0 else -slope_m[g])
            self.min_m[g] = saturate(base_m[g] - reach, 0, MANTISSA_LIMIT)
            self.max_m[g] = saturate(base_m[g] + reach, 0, MANTISSA_LIMIT)
            self.slope_m[g] = slope_m[g]
            self.mid_m[g] = mid_m[g]
        for index in range(2):
            self.input_m[index] = input_m[index]
            self.input_limit[index] = limits[index]
        self.fuzzy = bool(fuzzy)
        self.set_gain_mantissas(base_m[0], base_m[1], base_m[2], bumpless)

    def set_gain_mantissas(self, kp_m, ki_m, kd_m, bumpless=True):
        """New base gains (clamped to [min_m, max_m]) from the next step on;
        bumpless folds the P and D change into the integral. Allocation-free."""
        base = self.base_m
        base[0] = saturate(kp_m, self.min_m[0], self.max_m[0])
        base[1] = saturate(ki_m, self.min_m[1], self.max_m[1])
        base[2] = saturate(kd_m, self.min_m[2], self.max_m[2])
        self._retune()
        gains = self.gains
        PIDUno.set_gain_mantissas(self, gains[0], gains[1], gains[2], bumpless)

    def _retune(self):
        """The gains the next step runs with: tuned by the offsets, or the base."""
        gains = self.gains
        if not self.fuzzy:
            for g in range(3):
                gains[g] = self.base_m[g]
            return
        for g in range(3):
            gain = (self.base_m[g] + self.mid_m[g]
                    + shr_round(self.offsets_q12[self.order[g]] * self.slope_m[g],
                                SLOPE_FRACTION_BITS))
            gains[g] = saturate(gain, self.min_m[g], self.max_m[g])

    # -- run time -----------------------------------------------------------------
    def reset(self, measurement=0):
        """PIDUno.reset, and the fuzzy deltas at the centre."""
        PIDUno.reset(self, measurement)
        self.started = False
        self.last_error = 0
        offsets = self.offsets_q12
        for j in range(len(offsets)):
            offsets[j] = 0
        self._retune()

    def set_auto(self, setpoint, measurement):
        PIDUno.set_auto(self, setpoint, measurement)
        self.last_error = self.error
        self.started = True

    def update(self, setpoint, measurement):
        """One step; returns the PWM, within [out_min, out_max]."""
        error = self.measure(setpoint, measurement)
        change = 0
        if self.started:
            change = saturate(error - self.last_error, -ERROR_LIMIT, ERROR_LIMIT)
        self.started = True
        self.last_error = error
        if not self.auto:
            return self.output
        if self.fuzzy:
            # Fuzzify: positions on the E and EC sets; the centroids; the gains.
            limit = self.input_limit[0]
            ye = self.zero_q12[0] + saturate(error, -limit, limit) * self.input_m[0]
            limit = self.input_limit[1]
            yec = self.zero_q12[1] + saturate(change, -limit, limit) * self.input_m[1]
            self.centroid.evaluate_q12(ye, yec, self.offsets_q12)
            self._retune()
        return self.step()

    # -- reading back ---------------------------------------------------------------
    def gains_q16(self, g):
        """Gain g in use (after tuning), in Q16.16 (exact)."""
        return q16_from_mantissa(self.gains[g], g)

    def base_gains_q16(self, g):
        """The operator's base gain g as applied, in Q16.16 (exact)."""
        return q16_from_mantissa(self.base_m[g], g)

    def gain_value(self, g):
        """The gain g in use, as a float per sample (tests, telemetry)."""
        return self.gains[g] / (1 << GAIN_FRACTION_BITS[g])


def tuning_q16(tuning):
    """A FuzzyTuning's ke, kec and scales as the wire's Q16.16 values."""
    return (to_fixed(tuning.ke, Q16_FRACTION_BITS), to_fixed(tuning.kec, Q16_FRACTION_BITS),
            tuple(to_fixed(s, Q16_FRACTION_BITS) for s in tuning.scales))


def uno_controller(pwm_limit, gains_q16, ke_q16, kec_q16, scales_q16, fuzzy=True, system=None):
    """A FuzzyPIDUno on +-pwm_limit, configured from the wire's values and reset."""
    controller = FuzzyPIDUno(-pwm_limit, pwm_limit, system)
    controller.configure_q16(gains_q16, ke_q16, kec_q16, scales_q16, fuzzy)
    controller.reset()
    return controller


def seed_fuzzy_pid_uno(axis="forward", pwm_limit=255, error_max_ticks=SEED_ERROR_MAX_TICKS,
                       error_step_max_ticks=SEED_ERROR_STEP_MAX_TICKS, system=None):
    """The built-in seed-fuzzy-pid controller for one axis on the Uno's path:
    the seed's gains as the base, FuzzyTuning.around's scales (each gain moves
    by +-50 % of its base, Ki from 0 to twice its base)."""
    gains = seed_gains(axis)
    tuning = FuzzyTuning.around(gains, error_max_ticks, error_step_max_ticks)
    ke_q16, kec_q16, scales_q16 = tuning_q16(tuning)
    return uno_controller(pwm_limit, tuple(to_fixed(g, Q16_FRACTION_BITS) for g in gains),
                          ke_q16, kec_q16, scales_q16, True, system)
