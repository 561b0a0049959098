"""The brain's geometry: from SET_PARAMS's integers to the integer factors its
control steps multiply by, in integer arithmetic only.

Each factor is an exact ratio of the parameters, with pi taken as 355/113
(2.7e-7 off, a hundred times finer than a 15-bit mantissa's step), made
mantissa / 2**shift by ratio_factor: the largest shift <= 15 whose rounded
mantissa stays below 2**15. The firmware (drive_geometry.h) runs the same
long division one quotient bit at a time, so the two agree to the bit with
no floating point: the Uno has none, and emulating CPython's doubles cost
it 4 KB of flash.

With D the wheel diameter and T the track in um, N encoder ticks per
revolution, P the control period in ms and Q = 2**10 (the profile's fraction):
    ticks per mm          1000 N / (pi D)            MOVE's distance
    ticks per degree      T N / (360 D)              TURN's angle (pi cancels)
    move speed            ticks per mm * Q * P / 1000   mm/s -> Q10 ticks per tick
    turn speed            ticks per degree * Q * P / 1000
    move, turn accel      accel * ticks per mm (degree) * Q * P**2 / 10**6, rounded, >= 1
    um per tick           pi D / N, within 4..8192   odometry
    mdeg per tick of difference   180000 D / (N T)   odometry (pi cancels)
RATIOS lists them as data: a reduced constant fraction and the parameters
multiplying its numerator and its denominator. The firmware interprets the
same table (generated into drive_config.h), so no formula is written twice.
Numerators and denominators stay below 2**62 over SET_PARAMS's range (and
accelerations up to 32767), which the firmware's 8-byte integers hold.
"""
from shared.drive.config import CONTROL_PERIOD_MS
from shared.drive.odometry import MDEG_HALF_TURN
from shared.drive.profile import FRACTION_BITS
from shared.errors import ConfigError
from shared.fixed import mul_shift

PI_NUMERATOR = 355
PI_DENOMINATOR = 113
FACTOR_BITS = 15
FACTOR_LIMIT = 1 << FACTOR_BITS
FACTOR_MAX_SHIFT = 15
# A distance or angle factor with fewer significant bits would round MOVE and
# TURN too coarsely: the geometry is refused instead.
MIN_KINEMATICS_MANTISSA = 64
INT_INPUT_LIMIT = (1 << 15) - 1      # |mm| and |deg| a conversion takes: products < 2**30
ACCEL_LIMIT_Q10 = (1 << 31) - 1
UM_PER_TICK_RANGE = (4, 8192)


def _gcd(a, b):
    while b:
        a, b = b, a % b
    return a


def _reduced(numerator, denominator):
    divisor = _gcd(numerator, denominator)
    return numerator // divisor, denominator // divisor


_Q = 1 << FRACTION_BITS
_P = CONTROL_PERIOD_MS
# The parameters a ratio multiplies by, as bits of its parameter masks.
D, T, N, ACCEL, TURN_ACCEL = 1, 2, 4, 8, 16
PARAMETER_BITS = 5
# How a ratio becomes what the brain holds.
KIND_DISTANCE = 0      # a factor with at least MIN_KINEMATICS_MANTISSA
KIND_FACTOR = 1        # a factor
KIND_UM_PER_TICK = 2   # a factor, within UM_PER_TICK_RANGE
KIND_ACCEL = 3         # acceleration_q10
# (name, kind, the constant part as a reduced fraction, the parameters that
# multiply its numerator, those that multiply its denominator); the factors
# first, the accelerations last (the firmware's DriveFactors is laid out so).
RATIOS = (
    ("ticks_per_mm", KIND_DISTANCE, _reduced(1000 * PI_DENOMINATOR, PI_NUMERATOR), N, D),
    ("ticks_per_deg", KIND_DISTANCE, _reduced(1, 360), T | N, D),
    ("move_speed", KIND_FACTOR, _reduced(PI_DENOMINATOR * _Q * _P, PI_NUMERATOR), N, D),
    ("turn_speed", KIND_FACTOR, _reduced(_Q * _P, 360 * 1000), T | N, D),
    ("um_per_tick", KIND_UM_PER_TICK, _reduced(PI_NUMERATOR, PI_DENOMINATOR), D, N),
    ("mdeg_per_diff", KIND_FACTOR, (MDEG_HALF_TURN, 1), D, N | T),
    ("move_accel_q10", KIND_ACCEL,
     _reduced(PI_DENOMINATOR * _Q * _P * _P, PI_NUMERATOR * 1000), ACCEL | N, D),
    ("turn_accel_q10", KIND_ACCEL, _reduced(_Q * _P * _P, 360 * 1000000), TURN_ACCEL | T | N, D),
)
WHAT = {"ticks_per_mm": "ticks per mm", "ticks_per_deg": "ticks per degree",
        "move_speed": "Q10 ticks per tick per mm/s", "turn_speed": "Q10 ticks per tick per deg/s",
        "um_per_tick": "um per tick", "mdeg_per_diff": "mdeg per tick of difference"}


def round_ratio(numerator, denominator):
    """numerator / denominator rounded half up (both >= 0, denominator > 0)."""
    return (2 * numerator + denominator) // (2 * denominator)


def ratio_factor(numerator, denominator, what):
    """(mantissa, shift) with numerator / denominator ~= mantissa / 2**shift:
    the largest shift <= 15 whose rounded mantissa is below 2**15."""
    if numerator <= 0 or round_ratio(numerator, denominator) >= FACTOR_LIMIT:
        raise ConfigError("this geometry gives %s = %d/%d, which a 15-bit factor cannot "
                          "hold" % (what, numerator, denominator))
    shift = 0
    while (shift < FACTOR_MAX_SHIFT
           and round_ratio(numerator << (shift + 1), denominator) < FACTOR_LIMIT):
        shift += 1
    return round_ratio(numerator << shift, denominator), shift


def kinematics_factor(numerator, denominator, what):
    mantissa, shift = ratio_factor(numerator, denominator, what)
    if mantissa < MIN_KINEMATICS_MANTISSA:
        raise ConfigError("this geometry gives %s = %d/%d, too small for the integer path "
                          "(fewer ticks per revolution or a smaller wheel)"
                          % (what, numerator, denominator))
    return mantissa, shift


def acceleration_q10(numerator, denominator):
    return min(max(1, round_ratio(numerator, denominator)), ACCEL_LIMIT_Q10)


def _within_um_per_tick_range(numerator, denominator):
    low, high = UM_PER_TICK_RANGE
    if not low * denominator <= numerator <= high * denominator:
        raise ConfigError("wheel_diameter_um / ticks_per_rev gives %.5g um per tick; the "
                          "odometry needs %d..%d" % (numerator / denominator, low, high))


def _product(constant, mask, parameters):
    value = constant
    for bit in range(PARAMETER_BITS):
        if mask >> bit & 1:
            value *= parameters[bit]
    return value


def evaluate(ratio, parameters):
    """One RATIOS entry over the parameters (d, t, n, accel, turn_accel)."""
    name, kind, (numerator, denominator), numerator_mask, denominator_mask = ratio
    numerator = _product(numerator, numerator_mask, parameters)
    denominator = _product(denominator, denominator_mask, parameters)
    if kind == KIND_ACCEL:
        return acceleration_q10(numerator, denominator)
    if kind == KIND_UM_PER_TICK:
        _within_um_per_tick_range(numerator, denominator)
    if kind == KIND_DISTANCE:
        return kinematics_factor(numerator, denominator, WHAT[name])
    return ratio_factor(numerator, denominator, WHAT[name])


def _check_positive(**values):
    for name in values:
        if not values[name] > 0:
            raise ConfigError("%s must be > 0, got %r" % (name, values[name]))


def odometry_factors(wheel_diameter_um, track_um, ticks_per_rev):
    """((um per tick), (mdeg per tick of difference)) as (mantissa, shift)."""
    _check_positive(wheel_diameter_um=wheel_diameter_um, track_um=track_um,
                    ticks_per_rev=ticks_per_rev)
    parameters = (wheel_diameter_um, track_um, ticks_per_rev, 0, 0)
    by_name = {ratio[0]: ratio for ratio in RATIOS}
    return (evaluate(by_name["um_per_tick"], parameters),
            evaluate(by_name["mdeg_per_diff"], parameters))


class DriveFactors:
    """What the brain derives from its geometry (SET_PARAMS) and accelerations
    (DriveSettings). Raises ConfigError for what the integer path cannot hold."""

    def __init__(self, wheel_diameter_um, track_um, ticks_per_rev, accel_mm_s2,
                 turn_accel_deg_s2):
        _check_positive(wheel_diameter_um=wheel_diameter_um, track_um=track_um,
                        ticks_per_rev=ticks_per_rev)
        parameters = (wheel_diameter_um, track_um, ticks_per_rev, max(accel_mm_s2, 0),
                      max(turn_accel_deg_s2, 0))
        (self.ticks_per_mm, self.ticks_per_deg, self.move_speed, self.turn_speed,
         self.um_per_tick, self.mdeg_per_diff, self.move_accel_q10,
         self.turn_accel_q10) = [evaluate(ratio, parameters) for ratio in RATIOS]

    def mm_to_ticks(self, distance_mm):
        return _scaled(distance_mm, self.ticks_per_mm, "distance_mm")

    def turn_deg_to_ticks(self, turn_deg):
        return _scaled(turn_deg, self.ticks_per_deg, "turn_deg")

    def move_speed_q10(self, speed_mm_s):
        mantissa, shift = self.move_speed
        return mul_shift(speed_mm_s, mantissa, shift)

    def turn_speed_q10(self, speed_deg_s):
        mantissa, shift = self.turn_speed
        return mul_shift(speed_deg_s, mantissa, shift)


def _scaled(value, factor, what):
    """value * mantissa / 2**shift, rounded half away from zero."""
    if not -INT_INPUT_LIMIT <= value <= INT_INPUT_LIMIT:
        raise ConfigError("%s %r is outside +-%d for the integer path"
                          % (what, value, INT_INPUT_LIMIT))
    mantissa, shift = factor
    return mul_shift(value, mantissa, shift)
