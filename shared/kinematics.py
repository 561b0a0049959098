"""Differential-drive kinematics (seed Ch. 1, Eq. 9 and 10), odometry, and the
seed's 8 setpoints as turn-then-straight plans (seed 2.3 and 2.4).

Frame: the seed's right-hand robot frame, X forward, Y to the left, so a
counter-clockwise (left) turn is a positive angle. Speeds are in any length
unit per second as long as the track is in the same length unit; the names
say mm.

Floats, for the host (the twin, planning, analysis). The brain's integer
conversions, which the firmware shares, are shared/drive/geometry.py's.
"""
import math

from shared.errors import AlexError, ConfigError
from shared.fixed import to_fixed

DEG_PER_RAD = 180.0 / math.pi


class UnknownSetpointError(AlexError):
    """A setpoint name that is not one of the seed's 8."""


class DriveGeometry:
    """Wheel size, track (distance between the wheels' contact points, the
    seed's d_w) and encoder resolution."""

    def __init__(self, wheel_diameter_mm, track_mm, ticks_per_rev):
        for name, value in (("wheel_diameter_mm", wheel_diameter_mm),
                            ("track_mm", track_mm), ("ticks_per_rev", ticks_per_rev)):
            if not value > 0:
                raise ConfigError("DriveGeometry %s must be > 0, got %r" % (name, value))
        self.wheel_diameter_mm = wheel_diameter_mm
        self.track_mm = track_mm
        self.ticks_per_rev = ticks_per_rev
        self.mm_per_tick = math.pi * wheel_diameter_mm / ticks_per_rev
        # Turning in place by theta moves each wheel along an arc of theta * track / 2.
        self.ticks_per_deg = (track_mm / 2.0) / DEG_PER_RAD / self.mm_per_tick

    def forward(self, v_left, v_right):
        """Eq. 9: wheel speeds -> (v, omega): v = (vr + vl)/2, omega = (vr - vl)/track."""
        return (v_right + v_left) / 2.0, (v_right - v_left) / self.track_mm

    def inverse(self, v, omega):
        """Eq. 10: (v, omega) -> (v_left, v_right) = (v - omega*track/2, v + omega*track/2)."""
        half_track_omega = omega * self.track_mm / 2.0
        return v - half_track_omega, v + half_track_omega

    def ticks_to_mm(self, ticks):
        return ticks * self.mm_per_tick

    def mm_to_ticks(self, distance_mm):
        return distance_mm / self.mm_per_tick

    def turn_deg_to_ticks(self, turn_deg):
        """Ticks each wheel runs (left backwards, right forwards for +) to turn in place."""
        return turn_deg * self.ticks_per_deg

    def ticks_to_turn_deg(self, ticks):
        return ticks / self.ticks_per_deg


def wrap_angle_rad(angle_rad):
    """The same angle in [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


class Odometry:
    """Pose (x_mm, y_mm, theta_rad) integrated from left and right tick deltas.

    Each step is taken as an exact circular arc (constant wheel speeds over the
    step): the chord is ds * sin(dtheta/2) / (dtheta/2), at heading
    theta + dtheta/2. It is exact for arcs and straight lines, unlike Euler.
    """

    def __init__(self, geometry, x_mm=0.0, y_mm=0.0, theta_rad=0.0):
        self.geometry = geometry
        self.reset(x_mm, y_mm, theta_rad)

    def reset(self, x_mm=0.0, y_mm=0.0, theta_rad=0.0):
        self.x_mm = x_mm
        self.y_mm = y_mm
        self.theta_rad = wrap_angle_rad(theta_rad)
        self.distance_mm = 0.0

    def update(self, left_ticks, right_ticks):
        """Advance by one step's encoder deltas."""
        left_mm = self.geometry.ticks_to_mm(left_ticks)
        right_mm = self.geometry.ticks_to_mm(right_ticks)
        ds_mm = (left_mm + right_mm) / 2.0
        dtheta = (right_mm - left_mm) / self.geometry.track_mm
        half = dtheta / 2.0
        # sin(h)/h, by its series near 0 where the division would lose digits.
        if abs(half) < 1e-4:
            chord_ratio = 1.0 - half * half / 6.0
        else:
            chord_ratio = math.sin(half) / half
        chord_mm = ds_mm * chord_ratio
        heading = self.theta_rad + half
        self.x_mm += chord_mm * math.cos(heading)
        self.y_mm += chord_mm * math.sin(heading)
        self.theta_rad = wrap_angle_rad(self.theta_rad + dtheta)
        self.distance_mm += abs(ds_mm)


# Heading of each seed setpoint (Fig 2.3), counter-clockwise positive. B turns
# left by 180 degrees (either way is the same heading; the seed's angles run 0..180).
SETPOINT_HEADINGS_DEG = {
    "F": 0, "LF": 45, "L": 90, "LB": 135, "B": 180, "RB": -135, "R": -90, "RF": -45,
}
SETPOINT_NAMES = ("LF", "L", "LB", "F", "B", "RF", "R", "RB")


class SetpointPlans:
    """The 8 setpoints as (turn in place, then straight) plans. straight_mm is
    the distance to F, B, L and R; diagonal_mm to LF, LB, RF and RB (by
    default straight_mm * sqrt(2), the corners of a square grid)."""

    def __init__(self, geometry, straight_mm, diagonal_mm=None):
        if diagonal_mm is None:
            diagonal_mm = straight_mm * math.sqrt(2.0)
        if not (0 < straight_mm < math.inf and 0 < diagonal_mm < math.inf):
            raise ConfigError("setpoint distances must be finite and > 0, got %r and %r"
                              % (straight_mm, diagonal_mm))
        self.geometry = geometry
        self.straight_mm = straight_mm
        self.diagonal_mm = diagonal_mm

    def _heading_deg(self, name):
        heading = SETPOINT_HEADINGS_DEG.get(name)
        if heading is None:
            raise UnknownSetpointError("unknown setpoint %r; valid setpoints: %s"
                                       % (name, ", ".join(SETPOINT_NAMES)))
        return heading

    def plan(self, name):
        """(turn_deg, forward_mm): rotate in place to face the setpoint, then go straight."""
        turn_deg = self._heading_deg(name)
        forward_mm = self.diagonal_mm if len(name) == 2 else self.straight_mm
        return turn_deg, forward_mm

    def plan_ticks(self, name):
        """(turn_ticks, forward_ticks) per wheel, rounded: the right wheel runs
        +turn_ticks and the left -turn_ticks, then both run forward_ticks."""
        turn_deg, forward_mm = self.plan(name)
        return (to_fixed(self.geometry.turn_deg_to_ticks(turn_deg), 0),
                to_fixed(self.geometry.mm_to_ticks(forward_mm), 0))
