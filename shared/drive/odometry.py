"""Integer dead reckoning from the two encoder counts, once per control tick.

The brain's pose, in the seed's frame (X forward at the start, Y to the
left, heading counter-clockwise): x_um, y_um and heading_mdeg (not wrapped:
the heading turned), since the last reset. The firmware runs the same integers, so the twin's trace of the Python
brain and of the firmware can be compared row for row.

Per tick, with dl and dr the wheels' tick deltas:
    heading += (dr - dl) * mdeg_per_tick_difference        (error-fed back, exact long-term)
    centre   = (dl + dr) / 2 * um_per_tick
    x += centre * cos(heading at mid-step), y += centre * sin(...)
sin and cos come from a quarter-wave table of 257 Q14 entries with linear
interpolation (error < 1e-4). Every product stays within +-2**30: wheel
deltas are saturated to +-2**14 ticks a tick, the centre step to +-2**15 um
(3.2 m/s at 100 Hz), and the geometry is refused unless 4 <= um per tick
<= 8192.
"""
import math

from shared.fixed import mul_shift, saturate, shr_round

MDEG_HALF_TURN = 180000
MDEG_TURN = 360000
SIN_TABLE_STEPS = 256                      # quarter wave: 0..90 degrees
ONE_Q14 = 1 << 14
SIN_Q14 = tuple(int(round(math.sin(i * math.pi / 2 / SIN_TABLE_STEPS) * ONE_Q14))
                for i in range(SIN_TABLE_STEPS + 1))
# Table position with 12 fraction bits, per mdeg: 256 * 4096 / 90000 ~= 5965 / 2**9
# (0.004 % low); 90000 * 5965 < 2**30.
TABLE_POS_PER_MDEG_M = 5965
TABLE_POS_PER_MDEG_SHIFT = 9
WHEEL_DELTA_LIMIT = 1 << 14
CENTRE_STEP_LIMIT_UM = 1 << 15
HEADING_LIMIT_MDEG = (1 << 30) - 1


def sin_q14(mdeg):
    """sin of an angle in mdeg within [-180000, 180000], as Q14."""
    negative = mdeg < 0
    if negative:
        mdeg = -mdeg
    if mdeg > 90000:
        mdeg = MDEG_HALF_TURN - mdeg
    position = (mdeg * TABLE_POS_PER_MDEG_M) >> TABLE_POS_PER_MDEG_SHIFT
    index = position >> 12
    if index >= SIN_TABLE_STEPS:
        value = ONE_Q14
    else:
        low = SIN_Q14[index]
        value = low + (((SIN_Q14[index + 1] - low) * (position & 4095) + 2048) >> 12)
    return -value if negative else value


def cos_q14(mdeg):
    """cos of an angle in mdeg within [-180000, 180000], as Q14."""
    shifted = 90000 - mdeg if mdeg >= -90000 else -270000 - mdeg
    return sin_q14(shifted)


def wrap_mdeg(mdeg):
    while mdeg >= MDEG_HALF_TURN:
        mdeg -= MDEG_TURN
    while mdeg < -MDEG_HALF_TURN:
        mdeg += MDEG_TURN
    return mdeg


class Odometry:
    def __init__(self):
        self.um_per_tick_m = 0
        self.um_per_tick_shift = 0
        self.mdeg_per_diff_m = 0
        self.mdeg_per_diff_shift = 0
        self.reset(0, 0)

    def configure(self, um_per_tick, mdeg_per_diff):
        """The (mantissa, shift) factors of geometry.odometry_factors, which
        refuses a geometry the integer path cannot hold."""
        self.um_per_tick_m, self.um_per_tick_shift = um_per_tick
        self.mdeg_per_diff_m, self.mdeg_per_diff_shift = mdeg_per_diff

    def reset(self, left_ticks, right_ticks):
        self.last_left = left_ticks
        self.last_right = right_ticks
        self.x_um = 0
        self.y_um = 0
        self.heading_mdeg = 0
        self.wrapped_mdeg = 0
        self.heading_residual = 0  # the heading step's rounding remainder, fed back

    def update(self, left_ticks, right_ticks):
        left_delta = saturate(left_ticks - self.last_left, -WHEEL_DELTA_LIMIT, WHEEL_DELTA_LIMIT)
        right_delta = saturate(right_ticks - self.last_right, -WHEEL_DELTA_LIMIT,
                               WHEEL_DELTA_LIMIT)
        self.last_left = left_ticks
        self.last_right = right_ticks
        if left_delta == 0 and right_delta == 0:
            return
        shift = self.mdeg_per_diff_shift
        scaled = (right_delta - left_delta) * self.mdeg_per_diff_m + self.heading_residual
        step_mdeg = shr_round(scaled, shift) if shift else scaled
        self.heading_residual = scaled - step_mdeg * (1 << shift)
        step_mdeg = saturate(step_mdeg, -MDEG_HALF_TURN, MDEG_HALF_TURN)
        # heading_mdeg is the heading turned since the reset, not wrapped (STATUS
        # reports it so: two turns read 720000); the trigonometry uses it wrapped.
        self.heading_mdeg = saturate(self.heading_mdeg + step_mdeg, -HEADING_LIMIT_MDEG,
                                     HEADING_LIMIT_MDEG)
        old = self.wrapped_mdeg
        self.wrapped_mdeg = wrap_mdeg(old + step_mdeg)
        centre_um = saturate(mul_shift(left_delta + right_delta, self.um_per_tick_m,
                                       self.um_per_tick_shift + 1),
                             -CENTRE_STEP_LIMIT_UM, CENTRE_STEP_LIMIT_UM)
        if centre_um == 0:
            return
        middle = wrap_mdeg(old + shr_round(step_mdeg, 1) if step_mdeg else old)
        self.x_um = saturate(self.x_um + shr_round(centre_um * cos_q14(middle), 14),
                             -(1 << 30) + 1, (1 << 30) - 1)
        self.y_um = saturate(self.y_um + shr_round(centre_um * sin_q14(middle), 14),
                             -(1 << 30) + 1, (1 << 30) - 1)
