"""Fuzzy self-tuning PID (seed Ch. 3, Fig 3.1): a fuzzy system retunes the
PID's gains every step from the error E and its change EC.

    E  = Ke  * e                  e  = setpoint - measurement, times the
                                  PID's direction (-1 for a reverse-acting loop)
    EC = Kec * (e - e_previous)   the change per step, as the seed's discrete loop has it
    (dKp, dKi, dKd) = fuzzy(E, EC)          E, EC clipped to their universes
    Kp = clamp(Kp0 + dKp * kp_scale, kp_range)   likewise Ki and Kd
and the PID runs one step with the clamped gains. Kp0, Ki0, Kd0 are the gains
the PID had when the tuner was made (the seed's hand-tuned values from its §2.5.2 tuning tables).
The first step has no previous error, so its EC is 0 rather than a spike.

The layer is written once (_FuzzyTunedPID) over the PIDs' one face; FuzzyPID
drives the float PID with the float engine, FuzzyPIDFixed drives PIDFixed
with the fixed-point engine and allocates nothing per step, so it is
what MicroPython and the Uno run. Gains in FuzzyPIDFixed are Q16.16 per sample,
as PIDFixed takes them.
"""
import math

from shared.errors import ConfigError
from shared.fixed import SPAN_U, mantissa_shift, mul_shift, saturate, shr_round, to_fixed
from shared.fuzzy.engine_fixed import FixedEngine
from shared.fuzzy.system import DEFAULT_POINTS, DEFUZZ_EXACT
from shared.fuzzy_pid_rules import INPUT_NAMES, OUTPUT_NAMES, build_seed_system
from shared.pid import PID, PIDFixed, check_inputs, check_int_inputs

GAIN_NAMES = ("kp", "ki", "kd")
MANTISSA_BITS = 17
ERROR_CLAMP = 1 << 28          # beyond any e_limit; keeps the change per step within 2**29
GAIN_LIMIT_Q16 = (1 << 29) - 1
INPUT_LIMIT = (1 << 29) - 1    # as PIDFixed's


class FuzzyTuning:
    """The scaling between a PID and its fuzzy tuner; the same for both paths.

    ke, kec       quantization factors onto the E and EC universes; the common
                  choice is ke = 3 / e_max and kec = 3 / de_max on [-3, 3];
    scales        (kp_scale, ki_scale, kd_scale): gain change per unit of dK;
    ranges        ((kp_min, kp_max), (ki_min, ki_max), (kd_min, kd_max)).
    """

    def __init__(self, ke, kec, scales, ranges):
        if not (_finite(ke) and _finite(kec) and ke > 0 and kec > 0):
            raise ConfigError(f"fuzzy-PID quantization factors must be finite and > 0, "
                              f"got ke={ke}, kec={kec}")
        if len(scales) != 3 or len(ranges) != 3:
            raise ConfigError("fuzzy-PID needs 3 scales and 3 ranges (kp, ki, kd)")
        for name, scale in zip(GAIN_NAMES, scales):
            if not _finite(scale):
                raise ConfigError(f"fuzzy-PID {name} scale must be finite, got {scale}")
        for name, (low, high) in zip(GAIN_NAMES, ranges):
            if not (_finite(low) and _finite(high)):
                raise ConfigError(f"fuzzy-PID {name} range [{low}, {high}] must be finite")
            if not low <= high:
                raise ConfigError(f"fuzzy-PID {name} range [{low}, {high}] is empty")
        self.ke = float(ke)
        self.kec = float(kec)
        self.scales = tuple(float(s) for s in scales)
        self.ranges = tuple((float(lo), float(hi)) for lo, hi in ranges)

    @classmethod
    def around(cls, base_gains, error_max, error_step_max, spread=0.5):
        """A tuner for errors up to error_max and changes up to error_step_max
        per step, letting each gain move by +-spread of its base over the seed's
        [-3, 3] output range (dKi only upward to 2x: Tab 3.2 is mostly NB at
        large error, which then drives Ki to 0 rather than negative)."""
        if not (_finite(error_max) and _finite(error_step_max)
                and error_max > 0 and error_step_max > 0):
            raise ConfigError(f"fuzzy-PID error_max and error_step_max must be finite and "
                              f"> 0, got {error_max} and {error_step_max}")
        kp0, ki0, kd0 = base_gains
        scales = (kp0 * spread / 3, ki0 / 3, kd0 * spread / 3)
        ranges = ((kp0 * (1 - spread), kp0 * (1 + spread)), (0.0, 2 * ki0),
                  (kd0 * (1 - spread), kd0 * (1 + spread)))
        return cls(3.0 / error_max, 3.0 / error_step_max, scales, ranges)


def _finite(x):
    return isinstance(x, (int, float)) and math.isfinite(x)


def _output_order(system):
    names = [v.name for v in system.outputs]
    inputs = [v.name for v in system.inputs]
    if inputs != list(INPUT_NAMES):
        raise ConfigError(f"a fuzzy-PID system takes inputs {', '.join(INPUT_NAMES)}, "
                          f"'{system.name}' has {', '.join(inputs)}")
    order = []
    for name in OUTPUT_NAMES:
        if name not in names:
            raise ConfigError(f"a fuzzy-PID system needs outputs {', '.join(OUTPUT_NAMES)}; "
                              f"'{system.name}' has {', '.join(names)}")
        order.append(names.index(name))
    return order


class _FuzzyTunedPID:
    """The fuzzy tuning layer, written once over the PIDs' one face (tunings,
    set_tunings, direction, update, reset). A subclass gives the number
    format only: _check(setpoint, measurement) refuses what the PID would
    refuse, _error(setpoint, measurement) is the error as the PID sees it,
    and _retune(error, change) fills self.gains in the PID's tunings format.

    The error is taken with the PID's direction: a reverse-acting loop's PID
    works on measurement - setpoint, and its tuner must see that same error,
    or it would retune as if every error had the opposite sign."""

    def _start(self, pid, system):
        self.pid = pid
        self.system = system or build_seed_system()
        self.order = _output_order(self.system)
        self.base_gains = pid.tunings
        self.last_error = 0
        self.started = False

    def update(self, setpoint, measurement):
        # Checked before anything changes: a rejected input leaves the state
        # (last error, deltas, gains) as it was, so the next valid step is normal.
        self._check(setpoint, measurement)
        error = self._error(setpoint, measurement)
        # The first step has no previous error: its EC is 0 rather than a spike.
        change = error - self.last_error if self.started else 0
        self.last_error = error
        self.started = True
        self._retune(error, change)
        gains = self.gains
        self.pid.set_tunings(gains[0], gains[1], gains[2])
        return self.pid.update(setpoint, measurement)

    def reset(self, measurement=0):
        self.started = False
        self.last_error = 0
        base = self.base_gains
        self.pid.set_tunings(base[0], base[1], base[2])
        self.pid.reset(measurement)


class FuzzyPID(_FuzzyTunedPID):
    """The float path: PID and the float engine, gains in PID's per-second units."""

    def __init__(self, pid, tuning, system=None, defuzz=DEFUZZ_EXACT, points=DEFAULT_POINTS):
        self._start(pid, system)
        self.tuning = tuning
        self.defuzz = defuzz
        self.points = points
        self.gains = [0.0, 0.0, 0.0]
        self.deltas = [0.0, 0.0, 0.0]       # last dKp, dKi, dKd in universe units

    def _check(self, setpoint, measurement):
        check_inputs(setpoint, measurement)

    def _error(self, setpoint, measurement):
        return self.pid.direction * (setpoint - measurement)

    def _retune(self, error, change):
        tuning = self.tuning
        outputs = self.system.evaluate([tuning.ke * error, tuning.kec * change],
                                       self.defuzz, self.points)
        for g in range(3):
            delta = outputs[self.order[g]]
            self.deltas[g] = delta
            low, high = tuning.ranges[g]
            self.gains[g] = saturate(self.base_gains[g] + delta * tuning.scales[g], low, high)


def _zero_u(var):
    zero_u = to_fixed((0.0 - var.low) / (var.high - var.low), 12)
    if not -SPAN_U <= zero_u <= 2 * SPAN_U:
        raise ConfigError(f"fuzzy-PID input '{var.name}': 0 lies more than one range-width "
                          f"outside [{var.low}, {var.high}], beyond the fixed-point path")
    return zero_u


class FuzzyPIDFixed(_FuzzyTunedPID):
    """The integer path: int setpoint and measurement, Q16 gains, _u positions.

    Per step: E_u = zero_u + e * ke_u_q16 / 2**16 (e first clamped so that the
    product stays below 2**28), the same for EC, then the fixed engine, then
    gain_q16 = base_q16 + dK_u * scale (scale as a 17-bit mantissa and a shift,
    so dK_u * mantissa < 2**29), clamped and handed to PIDFixed.set_tunings.
    update() allocates nothing.
    """

    def __init__(self, pid_fixed, tuning, system=None, defuzz=DEFUZZ_EXACT,
                 points=DEFAULT_POINTS):
        self._start(pid_fixed, system)
        self.tuning = tuning
        self.engine = FixedEngine(self.system, defuzz, points)
        self.base_gains_q16 = self.base_gains
        e_var, ec_var = self.system.inputs
        # Where E = 0 and EC = 0 sit, unclipped: a universe need not contain 0.
        self.e_zero_u = _zero_u(e_var)
        self.ec_zero_u = _zero_u(ec_var)
        self.ke_u_q16 = to_fixed(tuning.ke * SPAN_U / (e_var.high - e_var.low), 16)
        self.kec_u_q16 = to_fixed(tuning.kec * SPAN_U / (ec_var.high - ec_var.low), 16)
        if not 0 < self.ke_u_q16 < 1 << 28 or not 0 < self.kec_u_q16 < 1 << 28:
            raise ConfigError("fuzzy-PID ke/kec are out of the fixed-point range "
                              "(errors of less than 1/64 unit reach the universe edge)")
        # Beyond these the position is clamped anyway; clamping first keeps the
        # product below (2 * SPAN_U) * 2**16 + ke_u_q16 < 2**30.
        self.e_limit = ((abs(self.e_zero_u) + SPAN_U) << 16) // self.ke_u_q16 + 1
        self.ec_limit = ((abs(self.ec_zero_u) + SPAN_U) << 16) // self.kec_u_q16 + 1
        self.gain_base_q16 = [0, 0, 0]
        self.gain_mantissa = [0, 0, 0]
        self.gain_shift = [0, 0, 0]
        self.gain_min_q16 = [0, 0, 0]
        self.gain_max_q16 = [0, 0, 0]
        for g in range(3):
            self._gain_law(g, tuning)
        self.inputs_u = [0, 0]
        self.outputs_u = [0] * len(self.system.outputs)
        self.gains_q16 = [0, 0, 0]
        self.gains = self.gains_q16

    def _gain_law(self, g, tuning):
        """gain = K0 + (low + u * span / SPAN_U) * scale, in integers."""
        var = self.system.outputs[self.order[g]]
        scale = tuning.scales[g]
        self.gain_base_q16[g] = self.base_gains_q16[g] + to_fixed(var.low * scale, 16)
        try:
            # dK_u < 2**12 and |mantissa| < 2**17 keep the product below 2**29.
            # A shift of at most 30 keeps shr_round's half below 2**30.
            mantissa, shift = mantissa_shift(scale * (var.high - var.low) / SPAN_U * 65536,
                                             MANTISSA_BITS, 30)
        except ValueError:
            raise ConfigError(f"fuzzy-PID {GAIN_NAMES[g]} scale {scale} is too large "
                              f"for the fixed-point path")
        self.gain_mantissa[g] = mantissa
        self.gain_shift[g] = shift
        self.gain_min_q16[g] = to_fixed(tuning.ranges[g][0], 16)
        self.gain_max_q16[g] = to_fixed(tuning.ranges[g][1], 16)
        for value in (self.gain_base_q16[g], self.gain_min_q16[g], self.gain_max_q16[g]):
            if not -GAIN_LIMIT_Q16 <= value <= GAIN_LIMIT_Q16:
                raise ConfigError(f"fuzzy-PID {GAIN_NAMES[g]}: a gain of {value / 65536:g} "
                                  f"is beyond the fixed-point limit of "
                                  f"+-{GAIN_LIMIT_Q16 / 65536:g}")

    def _check(self, setpoint, measurement):
        if not (isinstance(setpoint, int) and isinstance(measurement, int)):
            check_int_inputs(setpoint, measurement, "FuzzyPIDFixed")

    def _error(self, setpoint, measurement):
        # Saturated first (as PIDFixed does), so error and change stay within 2**30.
        setpoint = saturate(setpoint, -INPUT_LIMIT, INPUT_LIMIT)
        measurement = saturate(measurement, -INPUT_LIMIT, INPUT_LIMIT)
        return saturate(self.pid.direction * (setpoint - measurement),
                        -ERROR_CLAMP, ERROR_CLAMP)

    def _retune(self, error, change):
        e = saturate(error, -self.e_limit, self.e_limit)
        ec = saturate(change, -self.ec_limit, self.ec_limit)
        self.inputs_u[0] = saturate(self.e_zero_u + shr_round(e * self.ke_u_q16, 16), 0, SPAN_U)
        self.inputs_u[1] = saturate(self.ec_zero_u + shr_round(ec * self.kec_u_q16, 16),
                                    0, SPAN_U)
        self.engine.evaluate_u(self.inputs_u, self.outputs_u)
        for g in range(3):
            gain_q16 = self.gain_base_q16[g] + mul_shift(
                self.outputs_u[self.order[g]], self.gain_mantissa[g], self.gain_shift[g])
            self.gains_q16[g] = saturate(gain_q16, self.gain_min_q16[g], self.gain_max_q16[g])


# The seed's hand-tuned gains (§2.5.2's tuning tables; Tab 2-3 names them), per
# control-loop iteration.
SEED_FORWARD_GAINS = (8.0, 0.001, 1.0)
SEED_STEERING_GAINS = (20.0, 0.0, 1.35)
SEED_AXES = {"forward": SEED_FORWARD_GAINS, "steering": SEED_STEERING_GAINS}
# The default quantization: errors up to 100 ticks and changes up to 20 ticks
# per step fill the [-3, 3] universes (a guess for a 192-tick wheel; tune it).
SEED_ERROR_MAX_TICKS = 100
SEED_ERROR_STEP_MAX_TICKS = 20


def seed_gains(axis="forward"):
    """The seed's hand-tuned (kp, ki, kd) per sample of one axis."""
    if axis not in SEED_AXES:
        raise ConfigError(f"unknown axis '{axis}' (use {' or '.join(sorted(SEED_AXES))})")
    return SEED_AXES[axis]


def seed_tuning(axis="forward"):
    """The FuzzyTuning of the built-in controller for one axis (per-sample gains)."""
    return FuzzyTuning.around(seed_gains(axis), SEED_ERROR_MAX_TICKS, SEED_ERROR_STEP_MAX_TICKS)


def seed_fuzzy_pid_fixed(axis="forward", pwm_limit=255, error_max_ticks=SEED_ERROR_MAX_TICKS,
                         error_step_max_ticks=SEED_ERROR_STEP_MAX_TICKS):
    """The built-in `seed-fuzzy-pid` controller for one axis, integer path:
    encoder-tick error in, signed PWM out, the seed's gains as the base."""
    gains = seed_gains(axis)
    pid = PIDFixed.from_per_sample_gains(gains[0], gains[1], gains[2], -pwm_limit, pwm_limit)
    return FuzzyPIDFixed(pid, FuzzyTuning.around(gains, error_max_ticks, error_step_max_ticks))


def seed_fuzzy_pid(axis="forward", dt_s=0.01, pwm_limit=255,
                   error_max_ticks=SEED_ERROR_MAX_TICKS,
                   error_step_max_ticks=SEED_ERROR_STEP_MAX_TICKS):
    """The same controller on the float path (per-second PID gains)."""
    kp, ki, kd = seed_gains(axis)
    pid = PID.from_per_sample_gains(kp, ki, kd, dt_s, -pwm_limit, pwm_limit)
    tuning = FuzzyTuning.around(pid.tunings, error_max_ticks, error_step_max_ticks)
    return FuzzyPID(pid, tuning)
