"""The brain's parameters and gains, as named fields, and their defaults.

DriveParams and Gains carry exactly the SET_PARAMS and SET_GAINS fields of
shared/protocol/messages.py (same names, same order, same units), so a
command's values become a record by name, never by position. DriveSettings
holds what the wire does not carry: the loop structure, the profile's
accelerations and the motor output shaping. Configuration time only: nothing
here runs in a control step.
"""
from shared.fixed import to_fixed
from shared.fuzzy_pid import (SEED_ERROR_MAX_TICKS, SEED_ERROR_STEP_MAX_TICKS,
                              SEED_FORWARD_GAINS, SEED_STEERING_GAINS, FuzzyTuning,
                              seed_tuning)
from shared.kinematics import SetpointPlans, SETPOINT_NAMES

CONTROL_PERIOD_MS = 10  # 100 Hz, the seed's Arduino loop; gains are per control tick
# Received commands wait while the next control tick is this close (ms), and
# run in the tick's pass after the motors' write: the longest command (a
# SET_PARAMS, ~35,000 cycles on the Uno, 2.2 ms) then ends before the tick's
# millisecond begins, so no command makes a control tick late. Both brains
# keep the same rule (robot.py commands_open), so a command takes effect at
# the same millisecond on each.
COMMAND_GUARD_MS = 3
# A closed-loop motion none of whose wheels moves for this long while one is
# driven stops as stalled (brain.py _track): the battery flat, the motors
# unplugged, both wheels blocked. The start boost breaks a TT motor away in
# well under 200 ms (host/sim/figures.py); a second leaves room for stiction.
STALL_MS = 1000

# Loop structures (docs/twin.md): the seed's single loop on one encoder with
# both wheels driven alike, or one loop per wheel against a shared reference.
STRUCTURE_SINGLE = 0
STRUCTURE_PER_WHEEL = 1
STRUCTURE_NAMES = {STRUCTURE_SINGLE: "single", STRUCTURE_PER_WHEEL: "per_wheel"}

PARAM_FIELDS = ("wheel_diameter_um", "track_um", "ticks_per_rev", "disconnect_limit_ticks",
                "pwm_deadband")
GAIN_FIELDS = ("kp_f_q16", "ki_f_q16", "kd_f_q16", "kp_a_q16", "ki_a_q16", "kd_a_q16", "fuzzy",
               "ke_q16", "kec_q16", "kp_scale_q16", "ki_scale_q16", "kd_scale_q16")


class DriveParams:
    """SET_PARAMS / PARAMS, by name."""
    __slots__ = PARAM_FIELDS

    def __init__(self, wheel_diameter_um=65000, track_um=140000, ticks_per_rev=192,
                 disconnect_limit_ticks=40, pwm_deadband=30):
        self.wheel_diameter_um = wheel_diameter_um
        self.track_um = track_um
        self.ticks_per_rev = ticks_per_rev
        self.disconnect_limit_ticks = disconnect_limit_ticks
        self.pwm_deadband = pwm_deadband

    @classmethod
    def from_wire(cls, values):
        return cls(*values)

    def to_wire(self):
        return (self.wheel_diameter_um, self.track_um, self.ticks_per_rev,
                self.disconnect_limit_ticks, self.pwm_deadband)


class Gains:
    """SET_GAINS / GAINS, by name: per-control-tick PID gains in Q16.16 for the
    forward (_f) and steering (_a) controllers (seed Tab 2-3), the fuzzy flag,
    the fuzzy quantisation factors and the output scales
    (Kp = Kp0 + dKp * kp_scale, likewise Ki and Kd)."""
    __slots__ = GAIN_FIELDS

    def __init__(self, kp_f_q16, ki_f_q16, kd_f_q16, kp_a_q16, ki_a_q16, kd_a_q16, fuzzy,
                 ke_q16, kec_q16, kp_scale_q16, ki_scale_q16, kd_scale_q16):
        self.kp_f_q16 = kp_f_q16
        self.ki_f_q16 = ki_f_q16
        self.kd_f_q16 = kd_f_q16
        self.kp_a_q16 = kp_a_q16
        self.ki_a_q16 = ki_a_q16
        self.kd_a_q16 = kd_a_q16
        self.fuzzy = fuzzy
        self.ke_q16 = ke_q16
        self.kec_q16 = kec_q16
        self.kp_scale_q16 = kp_scale_q16
        self.ki_scale_q16 = ki_scale_q16
        self.kd_scale_q16 = kd_scale_q16

    @classmethod
    def from_wire(cls, values):
        return cls(*values)

    def to_wire(self):
        return (self.kp_f_q16, self.ki_f_q16, self.kd_f_q16, self.kp_a_q16, self.ki_a_q16,
                self.kd_a_q16, self.fuzzy, self.ke_q16, self.kec_q16, self.kp_scale_q16,
                self.ki_scale_q16, self.kd_scale_q16)

    def axis_q16(self, axis):
        """(kp, ki, kd) of AXIS_FORWARD or AXIS_STEERING."""
        if axis == AXIS_FORWARD:
            return self.kp_f_q16, self.ki_f_q16, self.kd_f_q16
        return self.kp_a_q16, self.ki_a_q16, self.kd_a_q16

    def copy(self):
        return Gains(*self.to_wire())


AXIS_FORWARD = 0   # straight motions (MOVE, the straight leg of GOTO_SETPOINT)
AXIS_STEERING = 1  # turns on the spot (TURN, the turn of GOTO_SETPOINT)


def gains_from_float(forward, steering, fuzzy, ke, kec, scales):
    """Gains from per-tick floats: forward and steering are (kp, ki, kd)."""
    values = [to_fixed(g, 16) for g in tuple(forward) + tuple(steering)]
    values.append(1 if fuzzy else 0)
    values += [to_fixed(g, 16) for g in (ke, kec) + tuple(scales)]
    return Gains(*values)


# ALEX's default gains, per control tick (CONTROL_PERIOD_MS), found with
# `alex tune` on the twin's flat course and checked by `alex compare`
# (docs/results.md). The seed's (8, 0.001, 1) / (20, 0, 1.35) are SEED_GAINS.
DEFAULT_FORWARD_GAINS = (12.0, 0.25, 4.0)
DEFAULT_STEERING_GAINS = (12.0, 0.25, 4.0)
# The fuzzy layer's defaults (off until SET_GAINS turns it on): errors up to
# 100 ticks and changes up to 20 ticks per tick fill the [-3, 3] universes,
# each gain may move by +-50 % of its base (Ki from 0 to twice its base).
_SEED_FUZZY = seed_tuning("forward")
SEED_GAINS = gains_from_float(SEED_FORWARD_GAINS, SEED_STEERING_GAINS, False,
                              _SEED_FUZZY.ke, _SEED_FUZZY.kec, _SEED_FUZZY.scales)
_FUZZY = FuzzyTuning.around(DEFAULT_FORWARD_GAINS, SEED_ERROR_MAX_TICKS,
                            SEED_ERROR_STEP_MAX_TICKS)
DEFAULT_GAINS = gains_from_float(DEFAULT_FORWARD_GAINS, DEFAULT_STEERING_GAINS, False,
                                 _FUZZY.ke, _FUZZY.kec, _FUZZY.scales)
DEFAULT_PARAMS = DriveParams()


class DriveSettings:
    """What the wire does not carry: fixed when the brain is built."""

    def __init__(self, loop_structure=STRUCTURE_PER_WHEEL, accel_mm_s2=600,
                 turn_accel_deg_s2=720, boost_pwm=70, slew_pwm_per_tick=60,
                 settle_ticks=0, settle_ms=60, settle_timeout_ms=1500,
                 setpoint_turn_speed_deg_s=90, speed_feedforward_pwm=38, fuzzy_system=None):
        if loop_structure not in STRUCTURE_NAMES:
            raise ValueError("loop_structure must be one of %r" % (sorted(STRUCTURE_NAMES),))
        self.loop_structure = loop_structure
        self.accel_mm_s2 = accel_mm_s2          # straight motions
        self.turn_accel_deg_s2 = turn_accel_deg_s2
        self.boost_pwm = boost_pwm              # breakaway PWM for a wheel at rest
        self.slew_pwm_per_tick = slew_pwm_per_tick
        self.settle_ticks = settle_ticks        # a motion ends within this of its target...
        self.settle_ms = settle_ms              # ... held this long
        self.settle_timeout_ms = settle_timeout_ms  # or this long after the reference stops
        self.setpoint_turn_speed_deg_s = setpoint_turn_speed_deg_s
        # PWM per (tick per control tick) of reference speed, above the deadband:
        # the motor's slope. 38 for the twin's TT motor on 65 mm wheels at 192
        # ticks/rev (0.355 PWM per mm/s, host/sim/figures.py); 0 turns it off.
        self.speed_feedforward_pwm = speed_feedforward_pwm
        self.fuzzy_system = fuzzy_system        # None: the seed's Tab 3.1-3.3 (fuzzy_pid_rules.py)


def structure_by_name(name):
    for value in STRUCTURE_NAMES:
        if STRUCTURE_NAMES[value] == name:
            return value
    raise ValueError("unknown loop structure %r (use single or per_wheel)" % (name,))


# The 8 seed setpoints as turn-then-straight plans (shared/kinematics.py) on a
# 300 mm grid, as whole (angle_deg, distance_mm) in SETPOINT_NAMES order.
SETPOINT_GRID_MM = 300
_GRID = SetpointPlans(None, SETPOINT_GRID_MM)      # plan() needs no wheel geometry
SETPOINT_PLANS = tuple((to_fixed(_GRID.plan(name)[0], 0), to_fixed(_GRID.plan(name)[1], 0))
                       for name in SETPOINT_NAMES)
