"""Differential-drive kinematics (seed Eq. 9/10), conversions, odometry and the
8 seed setpoints."""
import math

import pytest
from hypothesis import assume, example, given, settings, strategies as st

from shared.errors import AlexError, ConfigError
from shared.kinematics import (SETPOINT_HEADINGS_DEG, SETPOINT_NAMES,
                               DriveGeometry, Odometry, SetpointPlans, UnknownSetpointError,
                               wrap_angle_rad)

# Per-test settings (a global profile would change other modules' tests too).
PROPERTY = settings(deadline=None, max_examples=150)

diameters = st.floats(20.0, 200.0)
tracks = st.floats(50.0, 500.0)
resolutions = st.sampled_from([12, 20, 48, 192, 360, 1000, 1440, 4096])
speeds = st.floats(-2000.0, 2000.0, allow_nan=False, allow_subnormal=False)
omegas = st.floats(-20.0, 20.0, allow_nan=False, allow_subnormal=False)


@st.composite
def geometries(draw):
    return DriveGeometry(draw(diameters), draw(tracks), draw(resolutions))


ALEX = DriveGeometry(wheel_diameter_mm=65.0, track_mm=150.0, ticks_per_rev=192)


def close(a, b, scale=1.0):
    return abs(a - b) <= 1e-9 * (scale + abs(a) + abs(b))


# ---- Eq. 9 and 10 ------------------------------------------------------------

def test_forward_is_eq_9():
    v, omega = ALEX.forward(v_left=100.0, v_right=300.0)
    assert v == 200.0 and omega == pytest.approx(200.0 / 150.0)
    assert ALEX.forward(250.0, 250.0) == (250.0, 0.0)          # straight: w = 0
    v, omega = ALEX.forward(-75.0, 75.0)                        # spin: v = 0, CCW +
    assert v == 0.0 and omega == pytest.approx(1.0)


def test_inverse_is_eq_10():
    v_left, v_right = ALEX.inverse(200.0, 2.0)
    assert (v_left, v_right) == (200.0 - 150.0, 200.0 + 150.0)
    # Seed 2.3.1: turning in place gives equal and opposite wheel speeds w*d/2.
    assert ALEX.inverse(0.0, 1.0) == (-75.0, 75.0)


@PROPERTY
@given(geometries(), speeds, omegas)
def test_forward_of_inverse_is_the_identity(geometry, v, omega):
    back_v, back_omega = geometry.forward(*geometry.inverse(v, omega))
    assert close(back_v, v, 1.0 + abs(omega) * geometry.track_mm)
    assert close(back_omega, omega, 1.0 + abs(v) / geometry.track_mm)


@PROPERTY
@example(ALEX, 0.0, 1e-300)
@given(geometries(), speeds, speeds)
def test_inverse_of_forward_is_the_identity(geometry, v_left, v_right):
    back_left, back_right = geometry.inverse(*geometry.forward(v_left, v_right))
    assert close(back_left, v_left, abs(v_right)) and close(back_right, v_right, abs(v_left))


# ---- ticks, mm and degrees -------------------------------------------------------

def test_one_revolution_is_one_circumference_and_a_spin_is_pi_times_track():
    assert ALEX.ticks_to_mm(192) == pytest.approx(math.pi * 65.0)
    # Turning 360 in place: each wheel runs the circle of diameter track.
    assert ALEX.turn_deg_to_ticks(360.0) * ALEX.mm_per_tick == pytest.approx(math.pi * 150.0)
    assert ALEX.ticks_to_turn_deg(ALEX.turn_deg_to_ticks(90.0)) == pytest.approx(90.0)


@PROPERTY
@given(geometries(), st.floats(-1e5, 1e5, allow_nan=False))
def test_ticks_mm_round_trip(geometry, distance_mm):
    assert close(geometry.ticks_to_mm(geometry.mm_to_ticks(distance_mm)), distance_mm)
    assert close(geometry.ticks_to_turn_deg(geometry.turn_deg_to_ticks(distance_mm)), distance_mm)


def test_bad_geometry_is_refused_by_name():
    with pytest.raises(ConfigError, match="wheel_diameter_mm"):
        DriveGeometry(0, 150, 192)
    with pytest.raises(ConfigError, match="ticks_per_rev"):
        DriveGeometry(65, 150, -1)


# ---- odometry -------------------------------------------------------------------

def drive_square(odometry, geometry, side_ticks, steps_per_side, turn_ticks):
    for _ in range(4):
        for _ in range(steps_per_side):
            odometry.update(side_ticks / steps_per_side, side_ticks / steps_per_side)
        odometry.update(-turn_ticks, turn_ticks)


@PROPERTY
@given(geometries(), st.floats(100.0, 5000.0), st.integers(1, 50), st.booleans())
def test_a_closed_square_returns_to_the_origin(geometry, side_ticks, steps, left_turns):
    odometry = Odometry(geometry)
    quarter = geometry.turn_deg_to_ticks(90.0 if left_turns else -90.0)
    drive_square(odometry, geometry, side_ticks, steps, quarter)
    side_mm = geometry.ticks_to_mm(side_ticks)
    assert math.hypot(odometry.x_mm, odometry.y_mm) <= 1e-9 * side_mm * 4 + 1e-9
    assert abs(wrap_angle_rad(odometry.theta_rad)) <= 1e-9
    assert odometry.distance_mm == pytest.approx(4 * side_mm)


@PROPERTY
@given(geometries(), st.integers(100, 5000))
def test_a_square_with_whole_ticks_closes_within_the_rounding_bound(geometry, side_ticks):
    # With turns rounded to whole ticks each corner is off by at most half a
    # tick per wheel: dtheta <= mm_per_tick / track, and every later side
    # swings by its accumulated heading error.
    odometry = Odometry(geometry)
    drive_square(odometry, geometry, side_ticks, 1, round(geometry.turn_deg_to_ticks(90.0)))
    heading_error = geometry.mm_per_tick / geometry.track_mm
    side_mm = geometry.ticks_to_mm(side_ticks)
    bound = side_mm * heading_error * (1 + 2 + 3) + 1e-6
    assert math.hypot(odometry.x_mm, odometry.y_mm) <= bound


@PROPERTY
@given(geometries(), st.floats(-50.0, 50.0), st.floats(-50.0, 50.0), st.integers(1, 200))
def test_odometry_is_exact_on_arcs(geometry, left_ticks, right_ticks, steps):
    # Constant wheel deltas trace a circle; n small steps must land where one
    # big step of the same total does (exact-arc integration, not Euler).
    stepped = Odometry(geometry)
    for _ in range(steps):
        stepped.update(left_ticks, right_ticks)
    left_mm = geometry.ticks_to_mm(left_ticks * steps)
    right_mm = geometry.ticks_to_mm(right_ticks * steps)
    dtheta = (right_mm - left_mm) / geometry.track_mm
    ds = (left_mm + right_mm) / 2
    if abs(dtheta) < 1e-12:
        expected = (ds, 0.0)
    else:
        radius = ds / dtheta
        expected = (radius * math.sin(dtheta), radius * (1 - math.cos(dtheta)))
    scale = 1e-7 * (1 + abs(ds))
    assert abs(stepped.x_mm - expected[0]) <= scale
    assert abs(stepped.y_mm - expected[1]) <= scale
    assert abs(wrap_angle_rad(stepped.theta_rad - dtheta)) <= 1e-9 * (1 + abs(dtheta))


def test_odometry_frame_is_x_forward_y_left_ccw_positive():
    odometry = Odometry(ALEX)
    odometry.update(100, 100)
    assert odometry.x_mm == pytest.approx(ALEX.ticks_to_mm(100)) and odometry.y_mm == 0.0
    odometry.update(-10, 10)
    assert odometry.theta_rad > 0
    odometry.reset(x_mm=5.0, theta_rad=3 * math.pi)
    assert (odometry.x_mm, odometry.y_mm, odometry.distance_mm) == (5.0, 0.0, 0.0)
    assert odometry.theta_rad == pytest.approx(-math.pi)


# ---- the 8 setpoints --------------------------------------------------------------

def test_setpoint_headings_are_the_seeds():
    assert set(SETPOINT_NAMES) == set(SETPOINT_HEADINGS_DEG)
    plans = SetpointPlans(ALEX, straight_mm=300.0)
    expected = {"F": (0, 300.0), "LF": (45, 300.0 * math.sqrt(2)), "L": (90, 300.0),
                "LB": (135, 300.0 * math.sqrt(2)), "B": (180, 300.0),
                "RB": (-135, 300.0 * math.sqrt(2)), "R": (-90, 300.0),
                "RF": (-45, 300.0 * math.sqrt(2))}
    for name, (turn, forward) in expected.items():
        got_turn, got_forward = plans.plan(name)
        assert got_turn == turn and got_forward == pytest.approx(forward)
    custom = SetpointPlans(ALEX, straight_mm=250.0, diagonal_mm=400.0)
    assert custom.plan("LF") == (45, 400.0) and custom.plan("B") == (180, 250.0)


@PROPERTY
@given(geometries(), st.floats(50.0, 3000.0), st.floats(50.0, 3000.0),
       st.sampled_from(SETPOINT_NAMES))
def test_driving_a_plan_in_ticks_arrives_at_the_setpoint(geometry, straight, diagonal, name):
    plans = SetpointPlans(geometry, straight, diagonal)
    turn_ticks, forward_ticks = plans.plan_ticks(name)
    assert isinstance(turn_ticks, int) and isinstance(forward_ticks, int)
    odometry = Odometry(geometry)
    odometry.update(-turn_ticks, turn_ticks)     # rotate in place ...
    odometry.update(forward_ticks, forward_ticks)  # ... then straight
    heading = math.radians(SETPOINT_HEADINGS_DEG[name])
    distance = diagonal if len(name) == 2 else straight
    target = (distance * math.cos(heading), distance * math.sin(heading))
    # Half a tick of rounding in each: along the path and across it.
    along = geometry.mm_per_tick / 2
    across = distance * geometry.mm_per_tick / geometry.track_mm
    assert math.hypot(odometry.x_mm - target[0], odometry.y_mm - target[1]) <= (
        along + across + 1e-6)


def test_left_is_positive_y_and_right_is_negative_y():
    plans = SetpointPlans(ALEX, 300.0)
    for name, sign in (("L", 1), ("LF", 1), ("LB", 1), ("R", -1), ("RF", -1), ("RB", -1)):
        odometry = Odometry(ALEX)
        turn, forward = plans.plan_ticks(name)
        odometry.update(-turn, turn)
        odometry.update(forward, forward)
        assert sign * odometry.y_mm > 250.0 / math.sqrt(2), name


def test_an_unknown_setpoint_is_a_named_error_listing_the_valid_names():
    plans = SetpointPlans(ALEX, 300.0)
    with pytest.raises(UnknownSetpointError) as raised:
        plans.plan("FL")
    assert isinstance(raised.value, AlexError)
    for name in SETPOINT_NAMES:
        assert name in str(raised.value)
    with pytest.raises(UnknownSetpointError):
        plans.plan_ticks("north")
    with pytest.raises(ConfigError):
        SetpointPlans(ALEX, straight_mm=0.0)
