"""The float PID: its plain behaviour and Beauregard's refinements, as properties."""
import math

import pytest
from hypothesis import assume, given, settings, strategies as st

from shared.errors import AlexError, ConfigError
from shared.pid import PID

EPS = 1e-9
# Per-test settings (a global profile would change other modules' tests too).
PROPERTY = settings(deadline=None, max_examples=150)

gains = st.floats(0.0, 50.0, allow_nan=False)
positive_gains = st.floats(0.01, 50.0, allow_nan=False)
dts = st.sampled_from([0.001, 0.005, 0.01, 0.02, 0.1])
taus = st.floats(0.0, 0.5, allow_nan=False)
signals = st.floats(-1000.0, 1000.0, allow_nan=False)
histories = st.lists(st.tuples(signals, signals), min_size=1, max_size=40)


@st.composite
def limits(draw):
    low = draw(st.floats(-1000.0, 100.0, allow_nan=False))
    span = draw(st.floats(1.0, 2000.0, allow_nan=False))
    return low, low + span


@st.composite
def zero_limits(draw):
    """Output ranges that contain 0, like a signed PWM duty."""
    low = draw(st.floats(-2000.0, 0.0, allow_nan=False))
    high = draw(st.floats(0.0, 2000.0, allow_nan=False))
    assume(high - low >= 1.0)
    return low, high


# Small signals and gains for the bumpless tests: there the terms must stay
# inside the output range for "no bump" to be observable at all.
small_gains = st.floats(0.0, 5.0, allow_nan=False)
small_signals = st.floats(-20.0, 20.0, allow_nan=False)
small_histories = st.lists(st.tuples(small_signals, small_signals), min_size=1, max_size=40)
wide_limits = st.tuples(st.floats(-2000.0, -300.0), st.floats(300.0, 2000.0))


def make_pid(kp, ki, kd, dt, out_limits, tau=0.0, reverse=False):
    return PID(kp, ki, kd, dt, out_limits[0], out_limits[1], tau, reverse)


def run(pid, history):
    for setpoint, measurement in history:
        pid.update(setpoint, measurement)


def clone(kp, ki, kd, dt, out_limits, tau, history):
    pid = make_pid(kp, ki, kd, dt, out_limits, tau)
    run(pid, history)
    return pid


# ---- plain behaviour -------------------------------------------------------

def test_bad_configuration_is_a_named_error():
    with pytest.raises(ConfigError, match="dt_s"):
        PID(1, 0, 0, 0.0, -1, 1)
    with pytest.raises(ConfigError, match="out_min < out_max"):
        PID(1, 0, 0, 0.01, 1, 1)
    with pytest.raises(ConfigError, match="tau"):
        PID(1, 0, 0, 0.01, -1, 1, d_filter_tau_s=-0.1)
    assert issubclass(ConfigError, AlexError)


def test_p_only_is_kp_times_error_clamped():
    pid = PID(2.0, 0.0, 0.0, 0.01, -10.0, 10.0)
    assert pid.update(3.0, 1.0) == pytest.approx(4.0)
    assert pid.update(100.0, 0.0) == 10.0
    assert pid.update(-100.0, 0.0) == -10.0
    assert (pid.p_term, pid.i_term, pid.d_term) == (-200.0, 0.0, 0.0)


def test_integral_is_sum_of_ki_e_dt_and_derivative_is_on_measurement():
    pid = PID(0.0, 2.0, 0.5, 0.1, -100.0, 100.0)
    pid.reset(measurement=1.0)
    pid.update(5.0, 1.0)            # e = 4: integral 2*4*0.1 = 0.8, no motion
    assert pid.integral == pytest.approx(0.8)
    assert pid.update(5.0, 2.0) == pytest.approx(0.8 + 0.6 - 0.5 * (1.0 / 0.1))


def test_per_sample_gains_match_the_arduino_loop_of_the_seed():
    # Tab 2-3 forward gains, per loop iteration: u = kp*e + ki*sum(e) - kd*(m - m_prev).
    kp, ki_per_sample, kd_per_sample, dt = 8.0, 0.001, 1.0, 0.01
    pid = PID.from_per_sample_gains(kp, ki_per_sample, kd_per_sample, dt, -1e9, 1e9)
    assert (pid.ki, pid.kd) == (pytest.approx(0.1), pytest.approx(0.01))
    error_sum, previous = 0.0, 0.0
    for step in range(50):
        measurement = 30.0 * math.sin(step / 7.0)
        error = 100.0 - measurement
        error_sum += error
        arduino = kp * error + ki_per_sample * error_sum - kd_per_sample * (measurement - previous)
        previous = measurement
        assert pid.update(100.0, measurement) == pytest.approx(arduino, rel=1e-9, abs=1e-9)


@PROPERTY
@given(gains, gains, gains, dts, limits(), taus, histories)
def test_reverse_acting_mirrors_direct_acting(kp, ki, kd, dt, out_limits, tau, history):
    low, high = out_limits
    direct = PID(kp, ki, kd, dt, low, high, tau)
    reverse = PID(kp, ki, kd, dt, -high, -low, tau, reverse=True)
    for setpoint, measurement in history:
        assert reverse.update(setpoint, measurement) == pytest.approx(
            -direct.update(setpoint, measurement), abs=1e-9 * (1 + abs(direct.output)))


@PROPERTY
@given(gains, gains, gains, dts, limits(), taus, histories)
def test_output_always_within_limits(kp, ki, kd, dt, out_limits, tau, history):
    pid = make_pid(kp, ki, kd, dt, out_limits, tau)
    for setpoint, measurement in history:
        output = pid.update(setpoint, measurement)
        assert out_limits[0] <= output <= out_limits[1]
        assert min(out_limits[0], 0.0) <= pid.integral <= max(out_limits[1], 0.0)


# ---- anti-windup -----------------------------------------------------------
# Stated bound: for an output range that contains 0 (a signed PWM duty), after
# any time at a limit, with the measurement held, the FIRST
# step whose error has the opposite sign leaves the limit (1 step), provided
# kp*|e| > 0 or ki*|e|*dt > 0. A plain clamped-output PID without conditional
# integration would need up to (out_max - out_min) / (ki*|e|*dt) steps.
ANTI_WINDUP_STEPS = 1


@PROPERTY
@given(gains, positive_gains, gains, dts, zero_limits(), taus,
       st.floats(1.0, 1000.0), st.floats(1.0, 1000.0), st.integers(1, 3000),
       signals, st.booleans())
def test_anti_windup_leaves_the_limit_at_once_when_the_error_changes_sign(
        kp, ki, kd, dt, out_limits, tau, error_in, error_out, saturated_steps,
        measurement, upper):
    pid = make_pid(kp, ki, kd, dt, out_limits, tau)
    pid.reset(measurement)
    sign = 1.0 if upper else -1.0
    limit = out_limits[1] if upper else out_limits[0]
    steps_at_limit = 0
    for _ in range(saturated_steps):
        if pid.update(measurement + sign * error_in, measurement) == limit:
            steps_at_limit += 1
    assume(steps_at_limit > 0 and pid.output == limit)
    for step in range(1, ANTI_WINDUP_STEPS + 1):
        output = pid.update(measurement - sign * error_out, measurement)
        if output != limit:
            break
    assert output != limit and sign * (limit - output) > 0, (
        "output stayed at %r for %d step(s) after the error changed sign" % (limit, step))


def test_anti_windup_contrast_with_windup_and_with_a_clamp_alone():
    # Why the property above is not trivially true. An unbounded integral (the
    # beginner's PID) stays at the limit for hundreds of steps; a clamp alone
    # parks the integral at out_max, while conditional integration parks it at
    # what the limit needs (out_max - P), so it recovers with less overshoot.
    kp, ki, dt, low, high = 0.01, 0.2, 0.01, -100.0, 100.0
    pid = PID(kp, ki, 0.0, dt, low, high)
    wound_integral = clamped_integral = 0.0
    for _ in range(5000):
        pid.update(3000.0, 0.0)
        wound_integral += ki * 3000.0 * dt
        clamped_integral = min(high, clamped_integral + ki * 3000.0 * dt)
    wound_steps = 0
    while min(high, kp * -3000.0 + wound_integral) >= high:
        wound_integral += ki * -3000.0 * dt
        wound_steps += 1
    assert wound_steps > 400
    assert pid.integral == pytest.approx(high - kp * 3000.0) and clamped_integral == high
    assert pid.update(-3000.0, 0.0) == pytest.approx(high - 2 * kp * 3000.0 - ki * 3000.0 * dt)


# ---- gain changes ------------------------------------------------------------

@PROPERTY
@given(gains, gains, gains, gains, dts, limits(), taus, histories, signals, signals)
def test_a_ki_change_causes_no_bump(kp, ki, kd, new_ki, dt, out_limits, tau, history,
                                    setpoint, measurement):
    changed = clone(kp, ki, kd, dt, out_limits, tau, history)
    twin = clone(kp, ki, kd, dt, out_limits, tau, history)
    changed.set_tunings(kp, new_ki, kd)
    error = setpoint - measurement
    # Only the new step's increment feels the new ki; a "ki * sum(e)" PID would
    # jump by (new_ki - ki) * sum(e) * dt instead.
    bound = abs(new_ki - ki) * abs(error) * dt
    difference = changed.update(setpoint, measurement) - twin.update(setpoint, measurement)
    assert abs(difference) <= bound + EPS * (1 + abs(twin.output))


@PROPERTY
@given(small_gains, small_gains, small_gains, small_gains, small_gains, small_gains, dts,
       wide_limits, taus, small_histories)
def test_any_gain_change_with_bumpless_causes_no_bump(kp, ki, kd, new_kp, new_ki, new_kd,
                                                      dt, out_limits, tau, history):
    changed = clone(kp, ki, kd, dt, out_limits, tau, history)
    twin = clone(kp, ki, kd, dt, out_limits, tau, history)
    setpoint, measurement = history[-1]
    low, high = out_limits
    needed_integral = (changed.integral + (kp - new_kp) * changed.error
                       - (kd - new_kd) * changed.rate)
    # The integral is clamped to the output range; within it the fold is exact.
    # The margin leaves room for the next step's own integration.
    margin = abs(new_ki * changed.error * dt) + abs(ki * changed.error * dt) + 1e-6
    assume(low + margin < needed_integral < high - margin)
    assume(low + margin < twin.integral < high - margin)
    before = changed.p_term + changed.integral + changed.d_term
    changed.set_tunings(new_kp, new_ki, new_kd, bumpless=True)
    after = changed.p_term + changed.integral + changed.d_term
    assert after == pytest.approx(before, abs=1e-9 * (1 + abs(before)))
    # The next step with the same input: only what changes at a held input may
    # differ (the new ki's increment, and the new kd on the decaying filtered rate).
    rate_before = twin.rate
    twin_output = twin.update(setpoint, measurement)
    bound = (abs(new_ki - ki) * abs(changed.error) * dt
             + abs(new_kd - kd) * abs(twin.rate - rate_before))
    output = changed.update(setpoint, measurement)
    assert abs(output - twin_output) <= bound + 1e-9 * (1 + abs(twin_output))


def test_plain_set_gains_does_not_fold_a_kp_change():
    # The fuzzy-PID retunes every step and wants the plain form: a kp change
    # acts at once, by (new_kp - kp) * e.
    bumpless = PID(1.0, 0.0, 0.0, 0.01, -100.0, 100.0)
    plain = PID(1.0, 0.0, 0.0, 0.01, -100.0, 100.0)
    assert bumpless.update(10.0, 0.0) == plain.update(10.0, 0.0) == 10.0
    bumpless.set_tunings(3.0, 0.0, 0.0, bumpless=True)
    plain.set_tunings(3.0, 0.0, 0.0)
    assert plain.update(10.0, 0.0) == pytest.approx(30.0)
    assert bumpless.update(10.0, 0.0) == pytest.approx(10.0)
    assert bumpless.update(20.0, 0.0) == pytest.approx(40.0)   # new kp acts on new error


# ---- derivative ----------------------------------------------------------------

@PROPERTY
@given(gains, positive_gains, dts, limits(), taus, signals, signals, signals,
       st.integers(1, 20))
def test_a_setpoint_step_gives_no_derivative_kick(kp, kd, dt, out_limits, tau, measurement,
                                                  setpoint, new_setpoint, settle_steps):
    pid = make_pid(kp, 0.0, kd, dt, out_limits, tau)
    pid.reset(measurement)
    for _ in range(settle_steps):
        pid.update(setpoint, measurement)
    output = pid.update(new_setpoint, measurement)
    low, high = out_limits
    # The output is the P term alone: a derivative on the error would add
    # kd * (new_setpoint - setpoint) / dt here.
    assert output == pytest.approx(min(high, max(low, kp * (new_setpoint - measurement))),
                                   abs=1e-9 * (1 + abs(output)))
    assert pid.d_term == 0.0


@PROPERTY
@given(positive_gains, dts, st.floats(0.0, 0.5), st.floats(1.0, 100.0))
def test_d_filter_gain_at_nyquist_is_alpha_over_two_minus_alpha(kd, dt, tau, amplitude):
    pid = PID(0.0, 0.0, kd, dt, -1e12, 1e12, d_filter_tau_s=tau)
    alpha = dt / (tau + dt)
    settle = int(40 / alpha) + 2
    outputs = [pid.update(0.0, amplitude * (1 if k % 2 else -1)) for k in range(settle)]
    unfiltered_amplitude = kd * 2 * amplitude / dt
    filtered_amplitude = abs(outputs[-1])
    ratio = alpha / (2 - alpha)
    assert filtered_amplitude == pytest.approx(unfiltered_amplitude * ratio, rel=1e-6)
    if tau >= dt:
        assert filtered_amplitude <= unfiltered_amplitude / 3 * (1 + 1e-9)


@PROPERTY
@given(positive_gains, dts, st.floats(0.001, 0.5), st.lists(signals, min_size=2, max_size=80))
def test_d_filter_never_adds_energy_to_noise(kd, dt, tau, noise):
    filtered = PID(0.0, 0.0, kd, dt, -1e12, 1e12, d_filter_tau_s=tau)
    raw = PID(0.0, 0.0, kd, dt, -1e12, 1e12)
    filtered.reset(noise[0])
    raw.reset(noise[0])
    energy_filtered = energy_raw = 0.0
    for measurement in noise[1:]:
        energy_filtered += filtered.update(0.0, measurement) ** 2
        energy_raw += raw.update(0.0, measurement) ** 2
    # A first-order low-pass has gain <= 1 at every frequency, so from rest its
    # output energy can never exceed its input's.
    assert energy_filtered <= energy_raw * (1 + 1e-9) + 1e-9


# ---- manual and automatic ------------------------------------------------------

@PROPERTY
@given(small_gains, small_gains, small_gains, dts, wide_limits, taus, small_histories,
       st.floats(-1.2, 1.2), st.lists(signals, min_size=1, max_size=20), small_signals,
       small_signals)
def test_manual_to_auto_is_bumpless(kp, ki, kd, dt, out_limits, tau, history, held_fraction,
                                    manual_measurements, setpoint, measurement):
    pid = clone(kp, ki, kd, dt, out_limits, tau, history)
    held = held_fraction * (out_limits[1] if held_fraction > 0 else -out_limits[0])
    pid.set_manual(held)
    held_output = pid.output
    assert out_limits[0] <= held_output <= out_limits[1]
    for manual_measurement in manual_measurements:
        assert pid.update(setpoint, manual_measurement) == held_output
    assert not pid.auto
    error = setpoint - measurement
    margin = abs(ki * error * dt) + 1e-6
    assume(out_limits[0] + margin < held_output - kp * error < out_limits[1] - margin)
    pid.set_auto(setpoint, measurement)
    assert pid.auto
    first_auto = pid.update(setpoint, measurement)
    # A switch that kept the old integral would jump to kp*e + old integral.
    assert abs(first_auto - held_output) <= abs(ki * error * dt) + 1e-9 * (1 + abs(held_output))


def test_reset_empties_the_state_and_returns_to_auto():
    pid = PID(1.0, 5.0, 1.0, 0.01, -50.0, 50.0)
    for _ in range(20):
        pid.update(10.0, 2.0)
    pid.set_manual(7.0)
    pid.reset(measurement=3.0)
    assert pid.auto and pid.integral == 0.0 and pid.output == 0.0
    assert pid.update(3.0, 3.0) == 0.0      # no derivative from the old measurement


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_a_non_finite_input_is_refused_and_changes_nothing(bad):
    from shared.pid import PIDInputError
    pid = PID(2.0, 1.0, 0.1, 0.01, -10, 10)
    pid.update(1.0, 0.0)
    before = dict(vars(pid))
    with pytest.raises(PIDInputError, match="finite"):
        pid.update(1.0, bad)
    with pytest.raises(PIDInputError, match="finite"):
        pid.update(bad, 0.0)
    assert vars(pid) == before
    assert -10 <= pid.update(1.0, 0.0) <= 10
