"""Every number that enters a PID is checked: no NaN PWM from a NaN or inf
gain, input or limit, and a rejected input leaves the state untouched
(issue 11, items 5 and 6, and 14's seed_fuzzy_pid / from_float)."""
import math

import pytest
from hypothesis import given, settings, strategies as st

from shared.errors import AlexError, ConfigError
from shared.fuzzy_pid import seed_fuzzy_pid, seed_fuzzy_pid_fixed
from shared.pid import (FLOAT_DT_MIN_S, FLOAT_GAIN_LIMIT, FLOAT_INPUT_LIMIT, FLOAT_OUTPUT_LIMIT,
                        FLOAT_TIME_LIMIT_S, PID, PIDFixed, PIDInputError)

NAN, INF = float("nan"), float("inf")
BAD = [NAN, INF, -INF]


def pid():
    p = PID(2.0, 1.0, 0.1, 0.01, -10.0, 10.0)
    p.update(1.0, 0.0)
    return p


@pytest.mark.parametrize("bad", BAD)
@pytest.mark.parametrize("where", ["kp", "ki", "kd", "dt_s", "out_min", "out_max",
                                   "d_filter_tau_s"])
def test_a_non_finite_constructor_argument_is_refused(bad, where):
    args = dict(kp=1.0, ki=1.0, kd=1.0, dt_s=0.01, out_min=-10.0, out_max=10.0,
                d_filter_tau_s=0.0)
    args[where] = bad
    with pytest.raises(ConfigError, match=where):
        PID(**args)
    if where in ("out_min", "out_max"):
        return          # PIDFixed takes int limits: a float is refused as such (below)
    with pytest.raises(ConfigError, match=where):
        PIDFixed.from_float(**args)


@pytest.mark.parametrize("bad", BAD)
@pytest.mark.parametrize("call", [
    lambda p, x: p.set_tunings(x, 0, 0), lambda p, x: p.set_tunings(1, x, 0),
    lambda p, x: p.set_tunings(1, 0, x), lambda p, x: p.set_tunings(x, 0, 0, bumpless=True),
    lambda p, x: p.set_manual(x), lambda p, x: p.reset(x),
    lambda p, x: p.set_auto(x, 0.0), lambda p, x: p.set_auto(0.0, x)])
def test_a_non_finite_value_is_refused_and_changes_nothing(bad, call):
    p = pid()
    before = dict(vars(p))
    with pytest.raises(AlexError, match="finite"):
        call(p, bad)
    assert vars(p) == before
    assert math.isfinite(p.update(1.0, 0.0))


def test_an_infinite_gain_no_longer_gives_nan_at_zero_error():
    with pytest.raises(ConfigError):
        PID(kp=INF, ki=0, kd=0, dt_s=0.01, out_min=-1, out_max=1)


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(gains=st.tuples(*[st.floats(-FLOAT_GAIN_LIMIT, FLOAT_GAIN_LIMIT)] * 3),
       dt=st.floats(FLOAT_DT_MIN_S, FLOAT_TIME_LIMIT_S),
       tau=st.floats(0.0, FLOAT_TIME_LIMIT_S),
       limits=st.tuples(st.floats(-FLOAT_OUTPUT_LIMIT, FLOAT_OUTPUT_LIMIT),
                        st.floats(-FLOAT_OUTPUT_LIMIT, FLOAT_OUTPUT_LIMIT)),
       inputs=st.lists(st.tuples(st.floats(-FLOAT_INPUT_LIMIT / 2, FLOAT_INPUT_LIMIT / 2),
                                 st.floats(-FLOAT_INPUT_LIMIT / 2, FLOAT_INPUT_LIMIT / 2)),
                       min_size=1, max_size=6),
       new_gains=st.tuples(*[st.floats(-FLOAT_GAIN_LIMIT, FLOAT_GAIN_LIMIT)] * 3))
def test_whatever_is_accepted_gives_a_finite_output_within_the_limits(gains, dt, tau, limits,
                                                                      inputs, new_gains):
    low, high = min(limits), max(limits)
    if not low < high:
        return
    p = PID(gains[0], gains[1], gains[2], dt, low, high, tau)
    for i, (setpoint, measurement) in enumerate(inputs):
        if i == 2:
            p.set_tunings(*new_gains, bumpless=True)
        if i == 4:
            p.set_manual(setpoint)
            p.set_auto(setpoint, measurement)
        out = p.update(setpoint, measurement)
        assert math.isfinite(out) and low <= out <= high
        assert math.isfinite(p.integral) and math.isfinite(p.rate)


def test_a_rejected_fuzzy_pid_input_does_not_poison_the_next_step():
    fresh, poked = seed_fuzzy_pid(), seed_fuzzy_pid()
    for bad in BAD:
        with pytest.raises(PIDInputError):
            poked.update(bad, 0)
        with pytest.raises(PIDInputError):
            poked.update(100, bad)
    assert poked.update(100, 50) == fresh.update(100, 50)
    assert poked.update(90, 60) == fresh.update(90, 60)
    assert poked.deltas == fresh.deltas


def test_the_fixed_path_names_a_float_input():
    controller = seed_fuzzy_pid_fixed()
    with pytest.raises(PIDInputError, match="whole numbers"):
        controller.update(100.5, 0)
    fresh = seed_fuzzy_pid_fixed()
    assert controller.update(100, 0) == fresh.update(100, 0)
    fixed = PIDFixed(65536, 0, 0, -255, 255)
    for call in (lambda: fixed.update(1.5, 0), lambda: fixed.set_auto(0, 0.5),
                 lambda: fixed.reset(0.5), lambda: fixed.set_manual(1.5)):
        with pytest.raises(PIDInputError, match="whole number"):
            call()
    with pytest.raises(ConfigError, match="whole numbers"):
        fixed.set_tunings(1.5, 0, 0)
    with pytest.raises(ConfigError, match="whole numbers"):
        PIDFixed(65536, 0, 0, -255.0, 255)


def test_from_float_nan_is_a_named_error():
    with pytest.raises(ConfigError, match="PIDFixed kp must be a finite number"):
        PIDFixed.from_float(NAN, 0, 0, 0.01, -255, 255)
    with pytest.raises(ConfigError, match="finite"):
        PIDFixed.from_per_sample_gains(1.0, INF, 0, -255, 255)


@pytest.mark.parametrize("dt_s", [0, -0.01, NAN, INF])
def test_seed_fuzzy_pid_with_a_bad_dt_is_a_named_error(dt_s):
    with pytest.raises(ConfigError, match="dt_s"):
        seed_fuzzy_pid(dt_s=dt_s)
