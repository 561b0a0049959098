"""The twin's plant, courses and parameter file (issue 7 section 2 and its
physics tests). Expected values are worked out from the same parameters, in
closed form, not read off the plant."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from host.sim import figures
from host.sim.courses import (COURSE_NAMES, Course, Segment, course_from_arg, course_from_dict,
                               load_course, make_course)
from host.sim.params import (DEFAULT_PARAMS_PATH, load_params, params_to_dict,
                              with_overrides)
from host.sim import plant as plant_module
from host.sim.plant import Plant
from shared.errors import ConfigError

PARAMS = load_params()
FRICTIONLESS = with_overrides(PARAMS, {
    "motor": {"coulomb_n_m": 0.0, "stiction_n_m": 0.0, "viscous_n_m_s_per_rad": 0.0},
    "body": {"wheel_rolling_coefficient": 0.0, "caster_rolling_coefficient": 0.0},
    "battery": {"quiescent_current_a": 0.0}})
NOISY = with_overrides(PARAMS, {"encoder": {"noise_ticks_std": 0.3}})


def run(plant, left_pwm, right_pwm, seconds):
    for _ in range(round(seconds / plant.dt_s)):
        plant.step(left_pwm, right_pwm)
    return plant


def slope_course(slope_deg, side="both"):
    """A constant slope from well before the start to far beyond, so the
    robot starts on it."""
    return Course("slope", "test", "", [Segment(-1e4, 1e7, math.radians(slope_deg), side)])


def wheel_rolling_n_m(p):
    """The rolling resistance on one wheel on the flat (its share + half the caster's)."""
    b = p.body
    fc = b.caster_load_fraction
    per_n = (1 - fc) / 2 * b.wheel_rolling_coefficient + fc / 2 * b.caster_rolling_coefficient
    return b.mass_kg * b.gravity_m_s2 * per_n * b.wheel_diameter_mm / 2000


def breakaway_duty(p):
    """The duty at which a wheel's stall torque equals its static friction on the
    flat, at the unloaded battery voltage (an upper bound on what the loaded
    battery gives, so below it nothing may move)."""
    m = p.motor
    bat = p.battery
    volts = bat.open_circuit_v - bat.internal_resistance_ohm * bat.quiescent_current_a
    stall_n_m_per_duty = m.kt_n_m_per_a * volts / (m.resistance_ohm + p.driver.on_resistance_ohm)
    return (m.stiction_n_m + wheel_rolling_n_m(p)) / stall_n_m_per_duty


def terminal_speed_rad_s(p, duty=1.0, load_n_m=0.0):
    """Both wheels at the same duty on the same ground: the speed where the motor
    torque meets friction, viscous drag and load, with the battery sagging under
    both motors' current (a fixed point, linear in each unknown)."""
    m, bat = p.motor, p.battery
    r_total = m.resistance_ohm + p.driver.on_resistance_ohm
    kt, ke = m.kt_n_m_per_a, m.ke_v_s_per_rad
    resist_n_m = m.coulomb_n_m + wheel_rolling_n_m(p) + load_n_m
    volts = bat.open_circuit_v
    for _ in range(200):
        # kt (d V - ke w) / R = resist + b w
        damping = kt * ke / r_total + m.viscous_n_m_s_per_rad
        w = (kt * duty * volts / r_total - resist_n_m) / damping
        current = (duty * volts - ke * w) / r_total
        volts = bat.open_circuit_v - bat.internal_resistance_ohm * (
            bat.quiescent_current_a + 2 * duty * current)
    return w


# ---- physics ----------------------------------------------------------------

def test_the_defaults_break_away_within_the_probes_pwm_40_to_50():
    assert 40 <= breakaway_duty(PARAMS) * 255 <= 50


@settings(max_examples=25, deadline=None)
@given(st.floats(-0.95, 0.95), st.floats(-0.95, 0.95), st.integers(0, 2**16))
def test_no_motion_from_rest_without_torque_above_stiction(left, right, seed):
    limit = breakaway_duty(PARAMS) * 255
    left_pwm, right_pwm = int(left * limit), int(right * limit)
    plant = run(Plant(PARAMS, make_course("flat", seed), seed), left_pwm, right_pwm, 1.0)
    assert (plant.left_ticks, plant.right_ticks) == (0, 0)
    assert plant.left_speed_rad_s == plant.right_speed_rad_s == 0.0      # exactly: no creep
    assert (plant.x_mm, plant.y_mm, plant.heading_rad) == (0.0, 0.0, 0.0)
    assert plant.left_current_a != 0.0 or left_pwm == 0                  # the torque is there


def test_torque_just_above_stiction_moves_steadily_without_chatter():
    pwm = math.ceil(breakaway_duty(PARAMS) * 255 * 1.05)
    plant = Plant(PARAMS, make_course("flat"))
    speeds = []
    for _ in range(3000):
        plant.step(pwm, pwm)
        speeds.append(plant.left_speed_rad_s)
    started = next(i for i, w in enumerate(speeds) if w > 0.0)
    assert started < 50                                    # breaks away at once
    assert min(speeds[started:]) > 0.0                     # and never sticks again
    tail = speeds[-500:]
    assert max(tail) - min(tail) < 1e-6 * max(tail)        # a steady terminal speed
    assert plant.left_ticks > 100


def test_pwm_zero_works_and_a_rolling_robot_stops_exactly():
    plant = run(Plant(PARAMS, make_course("flat")), 255, 255, 1.0)
    assert plant.v_mm_s > 500
    run(plant, 0, 0, 1.0)
    assert plant.left_speed_rad_s == plant.right_speed_rad_s == 0.0
    ticks = (plant.left_ticks, plant.right_ticks)
    assert run(plant, 0, 0, 1.0).left_ticks == ticks[0] and plant.right_ticks == ticks[1]


def test_terminal_speed_is_the_no_load_speed_at_battery_voltage_without_friction():
    plant = run(Plant(FRICTIONLESS, make_course("flat")), 255, 255, 3.0)
    no_load_rad_s = FRICTIONLESS.battery.open_circuit_v / FRICTIONLESS.motor.ke_v_s_per_rad
    for speed in (plant.left_speed_rad_s, plant.right_speed_rad_s):
        assert speed == pytest.approx(no_load_rad_s, rel=0.05)
        assert speed == pytest.approx(no_load_rad_s, rel=1e-3)      # and in fact much closer


@pytest.mark.parametrize("pwm", [80, 160, 255, -200])
def test_terminal_speed_matches_the_motor_equation_with_friction_and_sag(pwm):
    plant = run(Plant(PARAMS, make_course("flat")), pwm, pwm, 3.0)
    expected = math.copysign(terminal_speed_rad_s(PARAMS, abs(pwm) / 255), pwm)
    assert plant.left_speed_rad_s == pytest.approx(expected, rel=0.01)
    assert plant.v_mm_s == pytest.approx(expected * PARAMS.body.wheel_diameter_mm / 2, rel=0.01)
    assert plant.battery_v < PARAMS.battery.open_circuit_v       # sags under load


def test_the_default_motor_runs_near_the_probes_200_rpm_at_6_v():
    # A free wheel (no rolling resistance) at 6 V: the probe's "~200 rpm no-load".
    free = with_overrides(PARAMS, {"body": {"wheel_rolling_coefficient": 0.0,
                                            "caster_rolling_coefficient": 0.0},
                                   "battery": {"internal_resistance_ohm": 0.0}})
    rpm = terminal_speed_rad_s(free) * 60 / (2 * math.pi)
    assert 190 <= rpm <= 210
    plant = run(Plant(free), 255, 255, 3.0)
    assert plant.left_speed_rad_s * 60 / (2 * math.pi) == pytest.approx(rpm, rel=0.01)


@settings(max_examples=15, deadline=None)
@given(st.floats(2.0, 15.0), st.sampled_from([160, 200, 255]))   # all start up 15 deg
def test_uphill_is_slower_than_flat_at_the_same_pwm(slope_deg, pwm):
    flat = run(Plant(PARAMS, make_course("flat")), pwm, pwm, 2.0)
    up = run(Plant(PARAMS, slope_course(slope_deg)), pwm, pwm, 2.0)
    assert 0 < up.v_mm_s < flat.v_mm_s
    assert up.left_ticks < flat.left_ticks
    assert up.left_current_a > flat.left_current_a          # the motor works harder


def test_full_pwm_still_climbs_the_steepest_built_in_hills_noticeably_slower():
    flat = run(Plant(PARAMS), 255, 255, 2.0).v_mm_s
    up = run(Plant(PARAMS, slope_course(15.0)), 255, 255, 2.0).v_mm_s
    assert 0.3 * flat < up < 0.8 * flat
    load = PARAMS.body.mass_kg * PARAMS.body.gravity_m_s2 / 2 * math.sin(math.radians(15)) * \
        PARAMS.body.wheel_diameter_mm / 2000
    assert up == pytest.approx(terminal_speed_rad_s(PARAMS, 1.0, load)
                               * PARAMS.body.wheel_diameter_mm / 2, rel=0.01)


def test_downhill_at_full_pwm_is_faster_than_flat():
    flat = run(Plant(PARAMS), 255, 255, 2.0).v_mm_s
    assert run(Plant(PARAMS, slope_course(-10.0)), 255, 255, 2.0).v_mm_s > flat


def test_coasting_rolls_further_than_braking():
    def stop_distance(zero_pwm):
        p = with_overrides(PARAMS, {"driver": {"zero_pwm": zero_pwm}})
        plant = run(Plant(p), 255, 255, 1.0)
        start = plant.path_mm
        run(plant, 0, 0, 2.0)
        assert plant.v_mm_s == 0.0
        return plant.path_mm - start
    assert stop_distance("coast") > 2 * stop_distance("brake")


def test_a_coasting_wheel_draws_no_current():
    p = with_overrides(PARAMS, {"driver": {"zero_pwm": "coast"}})
    plant = run(Plant(p), 255, 255, 0.5)
    plant.step(0, 255)
    assert plant.left_current_a == 0.0 and plant.right_current_a > 0.0


@settings(max_examples=15, deadline=None)
@given(st.sampled_from(["left", "right"]), st.integers(-255, 255), st.integers(-255, 255))
def test_a_held_wheel_counts_zero_ticks(side, left_pwm, right_pwm):
    plant = Plant(PARAMS)
    plant.hold_wheel(side)
    run(plant, left_pwm, right_pwm, 1.0)
    assert getattr(plant, side + "_ticks") == 0
    assert getattr(plant, side + "_speed_rad_s") == 0.0


def test_a_held_wheel_draws_its_stall_current_and_the_robot_pivots_about_it():
    plant = Plant(PARAMS)
    plant.hold_wheel("left")
    run(plant, 255, 255, 1.0)
    assert plant.left_ticks == 0 and plant.right_ticks > 100
    half_track = PARAMS.body.track_mm / 2
    # The centre stays half a track from the held wheel at (0, +half_track).
    assert math.hypot(plant.x_mm, plant.y_mm - half_track) == pytest.approx(half_track, abs=1e-3)
    r_total = PARAMS.motor.resistance_ohm + PARAMS.driver.on_resistance_ohm
    assert plant.left_current_a == pytest.approx(plant.battery_v / r_total)
    plant.hold_wheel("left", False)
    assert run(plant, 255, 255, 0.5).left_ticks > 0


def test_hold_wheel_names_its_sides():
    with pytest.raises(ValueError, match="left"):
        Plant(PARAMS).hold_wheel("middle")


@settings(max_examples=15, deadline=None)
@given(st.integers(50, 255), st.booleans())
def test_equal_pwms_on_flat_go_straight(pwm, backwards):
    pwm = -pwm if backwards else pwm
    plant = run(Plant(PARAMS), pwm, pwm, 1.5)
    assert abs(plant.heading_rad) < 1e-9 and abs(plant.y_mm) < 1e-6
    assert math.copysign(1, plant.x_mm) == math.copysign(1, pwm) and abs(plant.x_mm) > 10
    assert plant.x_mm == pytest.approx(plant.path_mm)
    assert abs(plant.left_ticks - plant.right_ticks) <= 1


@pytest.mark.parametrize("mismatch", [0.1, -0.1])
def test_a_stronger_motor_curves_the_robot_away_from_its_side(mismatch):
    p = with_overrides(PARAMS, {"motor": {"mismatch_fraction": mismatch}})
    plant = run(Plant(p), 200, 200, 2.0)
    # m > 0: the right motor is stronger (more torque, but also more back-EMF,
    # so slower at the same voltage once running); either way equal PWMs curve.
    assert abs(plant.heading_rad) > 0.02
    assert math.copysign(1, plant.heading_rad) == \
        math.copysign(1, plant.right_speed_rad_s - plant.left_speed_rad_s)
    mirrored = run(Plant(with_overrides(p, {"motor": {"mismatch_fraction": -mismatch}})),
                   200, 200, 2.0)
    assert mirrored.heading_rad == pytest.approx(-plant.heading_rad, rel=1e-9)


@settings(max_examples=15, deadline=None)
@given(st.integers(60, 255), st.booleans())
def test_opposite_pwms_turn_in_place(pwm, clockwise):
    left, right = (pwm, -pwm) if clockwise else (-pwm, pwm)
    plant = run(Plant(PARAMS), left, right, 1.0)
    assert abs(plant.x_mm) < 1e-6 and abs(plant.y_mm) < 1e-6 and abs(plant.path_mm) < 1e-6
    assert (plant.heading_rad < -0.5) if clockwise else (plant.heading_rad > 0.5)
    assert abs(plant.left_ticks + plant.right_ticks) <= 1          # the phases differ
    # Each wheel's arc is heading * half track.
    arc_mm = abs(plant.heading_rad) * PARAMS.body.track_mm / 2
    mm_per_tick = math.pi * PARAMS.body.wheel_diameter_mm / PARAMS.encoder.ticks_per_rev
    assert abs(plant.right_ticks) * mm_per_tick == pytest.approx(arc_mm, abs=2 * mm_per_tick)


def test_a_bump_under_one_wheel_loads_that_wheel_alone_and_turns_the_robot():
    plant = Plant(PARAMS, slope_course(10.0, side="left"))
    run(plant, 200, 200, 1.0)
    assert plant.left_slope_rad > 0 and plant.right_slope_rad == 0.0
    assert plant.left_current_a > plant.right_current_a
    assert plant.heading_rad > 0.01                  # the loaded left wheel lags: a left turn


def test_encoders_count_ticks_per_revolution_and_slip_on_slopes():
    tpr = PARAMS.encoder.ticks_per_rev
    plant = run(Plant(PARAMS), 150, 150, 2.0)
    circumference_mm = math.pi * PARAMS.body.wheel_diameter_mm
    assert plant.left_ticks == pytest.approx(plant.path_mm / circumference_mm * tpr, abs=1)
    up = run(Plant(PARAMS, slope_course(10.0)), 255, 255, 2.0)
    ground_ticks = up.path_mm / circumference_mm * tpr
    slip = PARAMS.encoder.slip_fraction_per_rad * math.radians(10)
    assert up.left_ticks == pytest.approx(ground_ticks * (1 + slip), abs=1)
    assert up.left_ticks > ground_ticks + 5


def test_pwm_outside_255_is_an_error():
    with pytest.raises(ValueError, match="-255..255"):
        Plant(PARAMS).step(256, 0)
    with pytest.raises(ValueError):
        Plant(PARAMS).step(0, -300)


def test_deadband_zeroes_small_pwms():
    p = with_overrides(PARAMS, {"driver": {"deadband_pwm": 60}})
    plant = run(Plant(p), 60, -60, 0.5)
    assert plant.left_current_a == 0.0 == plant.right_current_a
    assert run(Plant(p), 61, 61, 0.5).left_current_a > 0.0


def test_place_puts_the_robot_on_the_course_at_rest():
    course = Course("c", "test", "", [Segment(1000, 500, math.radians(8))])
    plant = Plant(PARAMS, course)
    plant.place(100.0, -50.0, math.pi / 2, 1250.0)
    assert plant.left_slope_rad == pytest.approx(math.radians(8), rel=1e-3)
    run(plant, 200, 200, 0.5)
    assert plant.x_mm == pytest.approx(100.0) and plant.y_mm > -50.0 + 10
    assert plant.path_mm - 1250.0 == pytest.approx(plant.y_mm + 50.0)


@pytest.mark.parametrize("course_name, left, right", [("flat", 150, 150), ("flat", 60, 200),
                                                     ("hills", 255, 255), ("bumps", 120, 120)])
def test_a_finer_step_gives_the_same_motion(course_name, left, right):
    """The integration has converged at 1 kHz: a 4x finer step moves the robot
    the same way within a fraction of a percent (and of a tick)."""
    ends = []
    for dt_s in (0.001, 0.00025):
        plant = Plant(with_overrides(PARAMS, {"sim": {"dt_s": dt_s}}),
                      make_course(course_name, 2), seed=2)
        ends.append(run(plant, left, right, 2.0))
    coarse, fine = ends
    assert coarse.path_mm == pytest.approx(fine.path_mm, rel=0.005)
    assert coarse.heading_rad == pytest.approx(fine.heading_rad, rel=0.005, abs=1e-3)
    assert abs(coarse.left_ticks - fine.left_ticks) <= 2
    assert abs(coarse.right_ticks - fine.right_ticks) <= 2


def test_time_advances_by_the_fixed_step():
    p = with_overrides(PARAMS, {"sim": {"dt_s": 0.0005}})
    plant = run(Plant(p), 100, 100, 0.25)
    assert plant.dt_s == 0.0005 and plant.time_s == pytest.approx(0.25, abs=1e-12)


# ---- determinism -------------------------------------------------------------

def tick_trace(params, course_name, seed, pwms):
    plant = Plant(params, make_course(course_name, seed), seed)
    trace = []
    for left, right in pwms:
        plant.step(left, right)
        trace.append((plant.left_ticks, plant.right_ticks))
    return trace, (plant.x_mm, plant.y_mm, plant.heading_rad)


@pytest.mark.parametrize("course_name", ["maze", "bumps"])
def test_the_same_seed_gives_identical_tick_sequences(course_name):
    pwms = [(200 + i % 50, 180 - i % 30) for i in range(4000)]
    first = tick_trace(NOISY, course_name, 7, pwms)
    assert first == tick_trace(NOISY, course_name, 7, pwms)
    assert first != tick_trace(NOISY, course_name, 8, pwms)


# ---- courses -----------------------------------------------------------------

def sample_slopes(course, step_mm=2.0):
    n = int(course.length_mm / step_mm) + 2
    return [(course.left_slope_rad(i * step_mm), course.right_slope_rad(i * step_mm))
            for i in range(-5, n)]


@pytest.mark.parametrize("name", COURSE_NAMES)
def test_built_in_courses_are_seeded_deterministically(name):
    a, b = make_course(name, 3), make_course(name, 3)
    assert a.to_dict() == b.to_dict() and a.name == name == a.kind and a.description
    if name != "flat":
        assert make_course(name, 4).to_dict() != a.to_dict()


@pytest.mark.parametrize("seed", range(20))
def test_built_in_slopes_are_plausible_for_a_1_kg_tt_robot(seed):
    for name in COURSE_NAMES:
        course = make_course(name, seed)
        slopes = sample_slopes(course)
        steepest = max(abs(s) for pair in slopes for s in pair)
        for seg in course.segments:
            if seg.length_mm > 200:              # hills and ramps; short bumps peak steeper
                assert abs(seg.slope_rad) <= math.radians(15.0)
        assert steepest <= math.radians(22.0)
        assert slopes[0] == (0.0, 0.0) and course.left_slope_rad(course.length_mm) == 0.0
    hills = sample_slopes(make_course("hills", seed))
    assert max(l for l, _ in hills) > math.radians(5)
    assert min(l for l, _ in hills) < -math.radians(5)
    assert min(s for s, _ in sample_slopes(make_course("up", seed))) >= 0.0
    assert max(s for s, _ in sample_slopes(make_course("down", seed))) <= 0.0
    bumps = make_course("bumps", seed)
    assert all(seg.side in ("left", "right") and 5.0 <= seg.height_mm <= 10.0
               for seg in bumps.segments)
    assert all(l == 0.0 or r == 0.0 for l, r in sample_slopes(bumps, 0.5))   # one wheel at a time


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(COURSE_NAMES), st.integers(0, 2**31))
def test_built_in_courses_are_smooth_and_round_trip_through_their_file_shape(name, seed):
    course = make_course(name, seed)
    slopes = sample_slopes(course, 0.5)
    for (l0, r0), (l1, r1) in zip(slopes, slopes[1:]):
        assert abs(l1 - l0) < 0.03 and abs(r1 - r0) < 0.03        # rad per 0.5 mm: no steps
    again = course_from_dict(course.to_dict())
    assert again.kind == "file" and again.length_mm == course.length_mm
    assert all(again.left_slope_rad(x) == pytest.approx(course.left_slope_rad(x), abs=1e-12)
               and again.right_slope_rad(x) == pytest.approx(course.right_slope_rad(x), abs=1e-12)
               for x in range(0, int(course.length_mm), 7))


def test_a_ramp_eases_in_and_holds_its_slope():
    seg = Segment(100, 1000, math.radians(10))
    assert seg.slope_at(99.9) == 0.0 and seg.slope_at(100.0) == 0.0
    assert 0 < seg.slope_at(150.0) < math.radians(10)
    assert seg.slope_at(600.0) == pytest.approx(math.radians(10))
    assert seg.slope_at(1100.0) == 0.0


def test_a_bump_rises_and_falls_by_its_height():
    seg = Segment(0, 80, math.atan(math.pi * 8 / 80), "left", "bump")
    rise = sum(math.tan(seg.slope_at(i * 0.01 + 0.005)) * 0.01 for i in range(4000))
    assert seg.height_mm == pytest.approx(8.0) and rise == pytest.approx(8.0, rel=1e-3)
    fall = sum(math.tan(seg.slope_at(i * 0.01 + 0.005)) * 0.01 for i in range(4000, 8000))
    assert fall == pytest.approx(-8.0, rel=1e-3)


def test_a_course_file_loads(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('description = "one ramp, one bump"\n'
                    '[[segment]]\nstart_mm = 100\nlength_mm = 400\nslope_deg = 8\n'
                    '[[segment]]\nstart_mm = 700\nlength_mm = 60\nheight_mm = 6\n'
                    'side = "right"\nshape = "bump"\n')
    course = load_course(path)
    assert course.name == "mine" and course.kind == "file" and len(course.segments) == 2
    assert course.left_slope_rad(300) == pytest.approx(math.radians(8))
    assert course.left_slope_rad(715) == 0.0 and course.right_slope_rad(715) > 0.0
    assert course_from_arg(str(path)).to_dict() == course.to_dict()
    assert course_from_arg("hills", 5).to_dict() == make_course("hills", 5).to_dict()


SEG9 = "[[segment]]\nstart_mm = 0\nlength_mm = 9\n"     # a segment lacking its slope
COURSE_FILE_ERRORS = [
    ("[[segment]]\nstart_mm = 0\nlength_mm = 10\n", "segment 1 needs slope_deg"),
    ("[[segment]]\nlength_mm = 10\nslope_deg = 3\n", "segment 1 needs start_mm"),
    ("[[segment]]\nstart_mm = 0\nlength_mm = 0\nslope_deg = 3\n", "length_mm = 0 is out of range"),
    (SEG9 + "slope_deg = 60\n", "slope_deg = 60 is out of range"),
    (SEG9 + "slope_deg = nan\n", "slope_deg must be finite"),
    ("[[segment]]\nstart_mm = 'a'\nlength_mm = 9\nslope_deg = 1\n", "start_mm must be a number"),
    (SEG9 + "slope_deg = 1\nside = 'up'\n", "side must be one of"),
    (SEG9 + "slope_deg = 1\nshape = 'step'\n", "shape must be one of"),
    (SEG9 + "slope = 1\n", "unknown key 'slope'"),
    (SEG9 + "shape = 'bump'\n", "either slope_deg (peak) or height_mm"),
    (SEG9 + "shape = 'bump'\nheight_mm = 50\n", "steeper than"),
    (SEG9 + "height_mm = 5\nslope_deg = 1\n", "height_mm is for bumps"),
    ("lenght_mm = 5\n", "unknown key 'lenght_mm'"),
    ("segment = 5\n", "[[segment]]"),
    ("[[segment]\n", "not valid TOML"),
]


def test_unknown_course_names_list_the_built_ins(tmp_path):
    with pytest.raises(ConfigError, match="flat, up, down, hills, bumps, maze"):
        make_course("mountain")
    with pytest.raises(ConfigError, match="no such file"):
        course_from_arg(str(tmp_path / "nowhere.toml"))
    with pytest.raises(ConfigError, match="cannot read"):
        load_course(tmp_path / "nowhere.toml")


# ---- parameters --------------------------------------------------------------

def test_the_defaults_file_holds_every_parameter_with_the_documented_figures():
    p = load_params()
    assert p is load_params(None)
    assert (p.motor.resistance_ohm, p.motor.ke_v_s_per_rad) == (5.0, 0.25)
    assert p.motor.kt_n_m_per_a == pytest.approx(0.12)
    assert (p.body.wheel_diameter_mm, p.body.track_mm) == (65.0, 140.0)
    assert p.encoder.ticks_per_rev == 192
    assert p.body.mass_kg == 1.0 and p.sim.dt_s == 0.001
    text = DEFAULT_PARAMS_PATH.read_text()
    for group, values in params_to_dict(p).items():
        assert f"[{group}]" in text
        for key in values:
            assert f"\n{key} = " in text


def test_a_user_file_overrides_keys_and_keeps_the_rest(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[motor]\nresistance_ohm = 4\n[sim]\ndt_s = 0.0005\n")
    p = load_params(path)
    assert p.motor.resistance_ohm == 4.0 and isinstance(p.motor.resistance_ohm, float)
    assert p.sim.dt_s == 0.0005 and p.motor.ke_v_s_per_rad == PARAMS.motor.ke_v_s_per_rad


PARAMS_FILE_ERRORS = [
    ("[motor]\nresistence_ohm = 4\n", "[motor] unknown key 'resistence_ohm'; [motor] takes"),
    ("[motors]\n", "unknown table [motors]"),
    ("[motor]\nresistance_ohm = 'four'\n", "[motor] resistance_ohm must be a number"),
    ("[motor]\nresistance_ohm = true\n", "[motor] resistance_ohm must be a number"),
    ("[motor]\nresistance_ohm = inf\n", "[motor] resistance_ohm must be finite"),
    ("[motor]\nresistance_ohm = 0\n",
     "[motor] resistance_ohm = 0 is out of range; use a value in (0"),
    ("[body]\nmass_kg = -1\n", "[body] mass_kg = -1 is out of range"),
    ("[encoder]\nticks_per_rev = 192.5\n", "[encoder] ticks_per_rev must be an integer"),
    ("[encoder]\nrandom_phase = 'yes'\n", "[encoder] random_phase must be true or false"),
    ("[driver]\nzero_pwm = 'float'\n", "[driver] zero_pwm must be one of 'brake', 'coast'"),
    ("[sim]\ndt_s = 0.01\n", "[sim] dt_s = 0.01 is out of range"),
    ("[motor]\nstiction_n_m = 0.001\n", "raise stiction_n_m or lower coulomb_n_m"),
    ("motor = 3\n", "motor must be a table"),
    ("[motor\n", "not valid TOML"),
]


@pytest.mark.parametrize("loader, text, message",
                         [(load_course, t, m) for t, m in COURSE_FILE_ERRORS] +
                         [(load_params, t, m) for t, m in PARAMS_FILE_ERRORS])
def test_file_errors_name_the_file_the_key_and_what_to_do(tmp_path, loader, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        loader(path)
    assert str(path) in str(error.value) and message in str(error.value)


def test_a_missing_params_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot read the twin parameter file"):
        load_params(tmp_path / "nowhere.toml")


# ---- the closed-form figures --------------------------------------------------

@pytest.mark.parametrize("slope_deg, pwm", [(0, 48), (0, 100), (0, 255), (10, 160), (10, 255),
                                            (15, 255), (-10, 0), (-10, 120), (5, 60)])
def test_the_figures_module_predicts_the_plants_terminal_speed(slope_deg, pwm):
    predicted = figures.terminal_speed_rad_s(PARAMS, pwm, slope_deg)
    plant = run(Plant(PARAMS, slope_course(slope_deg)), pwm, pwm, 3.0)
    assert plant.left_speed_rad_s == pytest.approx(predicted, rel=0.01, abs=1e-9)
    if slope_deg == 0:
        assert predicted == pytest.approx(terminal_speed_rad_s(PARAMS, pwm / 255), rel=1e-9)


@pytest.mark.parametrize("slope_deg", [0, 5, 10, 15])
def test_the_breakaway_pwm_is_where_the_plant_starts_to_move(slope_deg):
    start = figures.breakaway_pwm(PARAMS, slope_deg)
    course = slope_course(slope_deg)
    assert run(Plant(PARAMS, course), start - 1, start - 1, 0.5).left_ticks == 0
    assert run(Plant(PARAMS, course), start, start, 0.5).left_speed_rad_s > 0


def test_the_figures_table_prints(capsys):
    figures.main([])
    out = capsys.readouterr().out
    assert "breakaway_pwm" in out and "229 rpm" in out


# ---- the dry-friction solver ---------------------------------------------------

@settings(max_examples=400, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),                   # momentum r
       st.floats(1e-6, 1e-3), st.floats(-0.95, 0.95), st.floats(0.5, 2.0),   # K
       st.floats(0.0, 0.5), st.floats(0.0, 0.5), st.floats(1.0, 2.0), st.floats(1.0, 2.0),
       st.booleans(), st.booleans())
def test_the_friction_solver_meets_the_friction_law(rl, rr, a, coupling, ratio, f_l, f_r,
                                                    static_l, static_r, held_l, held_r):
    # K is a symmetric positive-definite mass-plus-damping matrix, as the plant's.
    k_11, k_22 = a, a * ratio
    k_12 = coupling * math.sqrt(k_11 * k_22)
    inv = plant_module._inverse_2x2(k_11, k_12, k_22)
    s_l = math.inf if held_l else f_l * static_l
    s_r = math.inf if held_r else f_r * static_r
    nl, nr, stuck_l, stuck_r = plant_module._solve_friction(
        rl, rr, *inv, s_l, s_r, f_l, f_r, not held_l, not held_r)
    # The impulses that produced these speeds: p = K u - r.
    p_l = k_11 * nl + k_12 * nr - rl
    p_r = k_12 * nl + k_22 * nr - rr
    scale = 1e-9 * (1 + abs(rl) + abs(rr))
    for speed, stuck, p, s, f, held in ((nl, stuck_l, p_l, s_l, f_l, held_l),
                                        (nr, stuck_r, p_r, s_r, f_r, held_r)):
        if stuck:
            assert speed == 0.0 and abs(p) <= s + scale
        else:
            assert not held and speed != 0.0
            assert p == pytest.approx(-math.copysign(f, speed), abs=scale)


def test_reversing_off_the_start_follows_the_terrain_behind_it():
    course = Course("behind", "test", "", [Segment(-400, 200, math.radians(10))])
    plant = run(Plant(PARAMS, course), -200, -200, 0.75)
    assert -400 < plant.path_mm < -200 and plant.left_slope_rad > 0
    run(plant, -200, -200, 1.0)
    assert plant.path_mm < -400 and plant.left_slope_rad == 0.0


def test_params_and_courses_pickle_for_worker_processes():
    import pickle
    course = make_course("maze", 3)
    assert pickle.loads(pickle.dumps(PARAMS)) == PARAMS
    again = pickle.loads(pickle.dumps(course))
    assert again.to_dict() == course.to_dict() and again.left_slope_rad(500) == \
        course.left_slope_rad(500)
