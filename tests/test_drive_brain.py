"""The brain's parts (shared/drive/) and its command-level promises."""
import math

from hypothesis import given, settings, strategies as st

from shared.drive import config
from shared.drive.brain import DriveBrain
from shared.drive.geometry import odometry_factors
from shared.drive.motor_output import PWM_MAX, MotorOutput
from shared.drive.odometry import Odometry, cos_q14, sin_q14
from shared.drive.profile import ONE_Q10, SPEED_LIMIT_Q10, TrapezoidProfile
from shared.kinematics import DriveGeometry, Odometry as FloatOdometry
from shared.protocol import messages as m
from shared.pid_uno import mantissa_from_q16
from unit_plant import UnitPlant


# Speeds from 10 mm/s (~96 in Q10 ticks per tick at 192 ticks/rev) up to the limit.
@given(st.integers(0, 5000), st.integers(64, SPEED_LIMIT_Q10), st.integers(1, 2000))
@settings(max_examples=300, deadline=None)
def test_the_profile_arrives_exactly_and_never_passes_the_target(ticks, cruise, accel):
    profile = TrapezoidProfile()
    profile.start(ticks, cruise, accel)
    last = 0
    steps = 0
    while not profile.done:
        position = profile.step()
        assert last <= position <= ticks * ONE_Q10
        assert position - last <= max(cruise, 1)
        last = position
        steps += 1
        assert steps <= ticks * ONE_Q10 // min(cruise, accel) + 2 * cruise // accel + 2
    assert profile.position_q10 == ticks * ONE_Q10


def test_the_profile_brakes_smoothly_to_the_target():
    profile = TrapezoidProfile()
    profile.start(2000, 9626, 58)
    speeds = []
    last = 0
    while not profile.done:
        position = profile.step()
        speeds.append(position - last)
        last = position
    peak = max(speeds)
    assert peak == 9626 and speeds[0] == 58
    # accelerates, cruises, then slows down: no step faster than the one before once braking
    braking = speeds[speeds.index(peak) + speeds[speeds.index(peak):].count(peak):]
    assert all(b <= a + 1 for a, b in zip(braking, braking[1:-1]))


def test_motor_output_compensates_the_deadband_boosts_from_rest_and_slews_up_only():
    out = MotorOutput(min_pwm=30, boost_pwm=70, slew_pwm_per_tick=40)
    assert out.shape(0, False) == 0
    assert out.shape(5, False) == 40          # boost 70, but at most +40 from 0
    assert out.shape(5, False) == 70          # still at rest: the boost
    assert out.shape(5, True) == 35           # turning: deadband + command, a drop is immediate
    assert out.shape(500, True) == 75         # saturating commands rise by the slew limit
    assert out.shape(-500, True) == -40       # reversing releases the old direction at once
    out.configure(30, 70, PWM_MAX)
    assert out.shape(-500, True) == -PWM_MAX and out.shape(0, True) == 0


# Up to 25 ticks a wheel per control tick (2.7 m/s): within the centre-step limit.
@given(st.lists(st.tuples(st.integers(-25, 25), st.integers(-25, 25)), min_size=1,
                max_size=400))
@settings(max_examples=150, deadline=None)
def test_integer_odometry_follows_the_float_odometry(steps):
    odometry = Odometry()
    odometry.configure(*odometry_factors(65000, 140000, 192))
    reference = FloatOdometry(DriveGeometry(65.0, 140.0, 192))
    left = right = 0
    for dl, dr in steps:
        left += dl
        right += dr
        odometry.update(left, right)   # counts
        reference.update(dl, dr)       # deltas
    path_mm = sum(abs(dl) + abs(dr) for dl, dr in steps) * 1.07 / 2
    assert abs(odometry.x_um / 1000 - reference.x_mm) <= 1 + 0.002 * path_mm
    assert abs(odometry.y_um / 1000 - reference.y_mm) <= 1 + 0.002 * path_mm
    heading_error = (odometry.wrapped_mdeg / 1000 - math.degrees(reference.theta_rad) + 180) \
        % 360 - 180
    assert abs(odometry.heading_mdeg - odometry.wrapped_mdeg) % 360000 == 0
    assert abs(heading_error) < 0.01


def test_sine_table_within_1e_4():
    worst = max(max(abs(sin_q14(mdeg) / 16384 - math.sin(math.radians(mdeg / 1000))),
                    abs(cos_q14(mdeg) / 16384 - math.cos(math.radians(mdeg / 1000))))
                for mdeg in range(-180000, 180001, 13))
    assert worst < 1e-4


def run(brain, plant, ticks, now_ms=0):
    """Control ticks on the unit plant; returns the left PWMs, one per tick."""
    pwms = []
    for _ in range(ticks):
        brain.tick(now_ms, plant.left_ticks, plant.right_ticks)
        pwms.append(brain.left_pwm)
        plant.step(brain.left_pwm, brain.right_pwm, config.CONTROL_PERIOD_MS)
        now_ms += config.CONTROL_PERIOD_MS
    return pwms


def test_new_gains_mid_motion_are_bumpless():
    """Halving Kp mid-motion: the next PWM is what it would have been with the
    old gains (the change of P goes into the integral), where a raw gain
    change kicks it by the change of Kp times the error."""
    def next_pwm(change):
        # No feedforward: the loop must track with a real error for the kick to show.
        brain = DriveBrain(config.DriveSettings(accel_mm_s2=3000, speed_feedforward_pwm=0),
                           gains=config.DEFAULT_GAINS)
        plant = UnitPlant()
        brain.start_move(2000, 600)
        run(brain, plant, 60)
        error = brain.reference_ticks - brain.last_left
        gains = list(config.DEFAULT_GAINS.to_wire())
        gains[0] //= 2
        if change == "bumpless":
            brain.set_gains(config.Gains.from_wire(gains))
        elif change == "raw":
            brain.controllers[config.AXIS_FORWARD][0].controller.set_gain_mantissas(
                mantissa_from_q16(gains[0], 0), mantissa_from_q16(gains[1], 1),
                mantissa_from_q16(gains[2], 2), False)
        return run(brain, plant, 1)[0], error
    unchanged, error = next_pwm(None)
    bumpless, _ = next_pwm("bumpless")
    raw, _ = next_pwm("raw")
    assert error >= 4  # the loop was tracking with a real error
    # After the switch the two differ only by the change of Kp times the change of error.
    assert abs(bumpless - unchanged) * 3 <= abs(raw - unchanged)
    assert abs(raw - unchanged) >= config.DEFAULT_FORWARD_GAINS[0] / 2 * error * 0.8


def test_get_gains_reports_the_gains_as_applied():
    brain = DriveBrain()
    gains = list(config.DEFAULT_GAINS.to_wire())
    gains[0] = 12 * 65536 + 100   # kp is held at 2**-8: the 100 / 65536 is rounded off
    gains[2] = 4 * 65536 + 200    # kd too, to 4 + 256 / 65536
    brain.set_gains(config.Gains.from_wire(gains))
    applied = brain.applied_gains().to_wire()
    assert applied[0] == 12 * 65536 and applied[2] == 4 * 65536 + 256
    assert applied[1] == gains[1] and applied[3:] == tuple(gains[3:])


def test_gains_the_fixed_path_cannot_hold_are_refused_and_nothing_changes():
    # (On the wire, SET_GAINS's field ranges already refuse these: the brain
    # refuses them too when they come another way.)
    brain = DriveBrain()
    before = brain.applied_gains().to_wire()
    gains = list(config.DEFAULT_GAINS.to_wire())
    gains[6] = 1   # fuzzy on...
    gains[7] = 0   # ... with ke = 0
    try:
        brain.set_gains(config.Gains.from_wire(gains))
        raised = False
    except Exception as error:
        raised = type(error).__name__ == "ConfigError"
    assert raised and brain.applied_gains().to_wire() == before


def test_a_lagging_wheel_disconnects_in_one_loop_and_is_corrected_in_two():
    for structure, expected in ((config.STRUCTURE_SINGLE, m.STATE_DISCONNECTED),
                                (config.STRUCTURE_PER_WHEEL, m.STATE_IDLE)):
        brain = DriveBrain(config.DriveSettings(loop_structure=structure))
        plant = UnitPlant(right_slip_tps=150)
        brain.start_move(1200, 250)
        run(brain, plant, 900)
        assert brain.state == expected, config.STRUCTURE_NAMES[structure]


def test_the_protocol_package_imports_only_itself_fixed_and_errors():
    import pathlib
    import re
    allowed = ("shared.protocol", "shared.fixed", "shared.errors")
    folder = pathlib.Path(__file__).resolve().parent.parent / "shared" / "protocol"
    for path in folder.glob("*.py"):
        for line in path.read_text().splitlines():
            found = re.match(r"\s*(?:from\s+(\S+)\s+import|import\s+(\S+))", line)
            if not found:
                continue
            module = found.group(1) or found.group(2)
            if module.startswith("shared") or module.startswith("host") \
                    or module.startswith("device"):
                assert module.startswith(allowed), (path.name, line)
