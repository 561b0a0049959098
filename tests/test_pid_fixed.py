"""PIDFixed: agreement with the float PID within a stated bound, anti-windup,
intermediates within +-2**30, and the golden vectors on CPython."""
import importlib.util
import json
import math
import sys

import pytest
from hypothesis import assume, given, settings, strategies as st

from conftest import REPO_ROOT, VECTORS_DIR
from int_range import IntsWithin2Pow30, assert_int_attributes_within
from pid_vector_replay import replay
from shared.errors import ConfigError
from shared.fixed import ONE_Q15, ONE_Q16, shr_round, to_fixed
import shared.pid as pid_module
from shared.pid import (DELTA_LIMIT, ERROR_LIMIT, GAIN_LIMIT_Q16, INPUT_LIMIT, OUTPUT_LIMIT,
                        PID, PIDFixed)

# Per-test settings (a global profile would change other modules' tests too).
PROPERTY = settings(deadline=None, max_examples=120)
DT_S = 0.01
Q12 = 4096.0


def effective_gains_q16(pid):
    """The gains PIDFixed really applies: mantissa * 2**exponent, in Q16."""
    kp = pid.kp_mantissa * 2.0 ** (4 - pid.kp_shift)
    ki = pid.ki_mantissa * 2.0 ** (4 - pid.ki_shift)
    kd = pid.kd_mantissa * 2.0 ** (8 - pid.kd_shift)
    return kp, ki, kd


def float_twin(fixed, reverse):
    """A float PID with exactly the fixed one's effective gains and filter."""
    kp_q16, ki_q16, kd_q16 = effective_gains_q16(fixed)
    alpha = fixed.d_filter_alpha_q15 / ONE_Q15
    tau = DT_S * (1.0 / alpha - 1.0)
    return PID(kp_q16 / ONE_Q16, ki_q16 / ONE_Q16 / DT_S, kd_q16 / ONE_Q16 * DT_S, DT_S,
               fixed.out_min, fixed.out_max, tau, reverse)


def set_float_gains(float_pid, fixed):
    kp_q16, ki_q16, kd_q16 = effective_gains_q16(fixed)
    float_pid.set_tunings(kp_q16 / ONE_Q16, ki_q16 / ONE_Q16 / DT_S, kd_q16 / ONE_Q16 * DT_S)


# Stated bound, output units, k = automatic steps so far (derivation in the
# module's comments and here): the output's own rounding 0.5; the P and D terms
# each round to 1/8192; the filtered delta (with its error feedback) is within
# 1 LSB of Q4 (1/16 tick) of the float filter, times kd per sample; every integral increment rounds to 1/8192 and the
# anti-windup min/max and the clamps are 1-Lipschitz, so the integral's error
# is at most k/8192 plus the P and D errors it is compared against.
def fixed_vs_float_bound(kd_q16, alpha_q15, steps):
    e_p = 0.5 / Q12
    filter_error_ticks = 0.0 if alpha_q15 == ONE_Q15 else 1.0 / 16
    e_d = 0.5 / Q12 + (kd_q16 / ONE_Q16) * filter_error_ticks
    return 0.5 + 2 * (e_p + e_d) + steps * (0.5 / Q12) + 1e-6


gains_q16 = st.tuples(st.integers(0, 40 * ONE_Q16), st.integers(0, ONE_Q16),
                      st.integers(0, 20 * ONE_Q16))


@st.composite
def fixed_setups(draw):
    kp_q16, ki_q16, kd_q16 = draw(gains_q16)
    out_min = -draw(st.integers(0, 4095))
    out_max = draw(st.integers(1, 4095))
    alpha_q15 = draw(st.one_of(st.just(ONE_Q15), st.integers(1 << 10, ONE_Q15)))
    reverse = draw(st.booleans())
    return PIDFixed(kp_q16, ki_q16, kd_q16, out_min, out_max, alpha_q15, reverse), reverse


@st.composite
def input_runs(draw):
    """Setpoint and measurement with |error| <= 2**14 and |delta| <= 2**10,
    the ranges where PIDFixed saturates nothing; optional new gains per step."""
    length = draw(st.integers(1, 150))
    measurement = draw(st.integers(-100000, 100000))
    steps = []
    for _ in range(length):
        measurement += draw(st.integers(-DELTA_LIMIT, DELTA_LIMIT))
        error = draw(st.integers(-ERROR_LIMIT, ERROR_LIMIT))
        new_gains = draw(st.one_of(st.none(), gains_q16))
        steps.append((measurement + error, measurement, new_gains))
    return steps


@PROPERTY
@given(fixed_setups(), input_runs())
def test_fixed_output_is_within_the_stated_bound_of_the_float_pid(setup, run):
    fixed, reverse = setup
    reference = float_twin(fixed, reverse)
    fixed.reset(run[0][1])
    reference.reset(run[0][1])
    # The integral carries the worst D error of any earlier step (see above).
    worst_kd_q16 = effective_gains_q16(fixed)[2]
    for step, (setpoint, measurement, new_gains) in enumerate(run, start=1):
        if new_gains is not None:
            fixed.set_tunings(*new_gains)
            set_float_gains(reference, fixed)
            worst_kd_q16 = max(worst_kd_q16, effective_gains_q16(fixed)[2])
        fixed_output = fixed.update(setpoint, measurement)
        float_output = reference.update(setpoint, measurement)
        assert isinstance(fixed_output, int)
        bound = fixed_vs_float_bound(worst_kd_q16, fixed.d_filter_alpha_q15, step)
        assert abs(fixed_output - float_output) <= bound, (step, fixed_output, float_output)


def test_fixed_tracks_float_on_the_seed_forward_loop():
    # The seed's forward controller (Tab 2-3) on a simple plant: the measured
    # worst difference is what the report quotes.
    fixed = PIDFixed.from_per_sample_gains(8, 0.001, 1, -255, 255)
    reference = float_twin(fixed, False)
    measurement = 0
    worst = 0.0
    for _ in range(2000):
        fixed_output = fixed.update(3000, measurement)
        float_output = reference.update(3000, measurement)
        worst = max(worst, abs(fixed_output - float_output))
        measurement += (fixed_output * 30) // 256
    # Measured 0.5146 (the output's rounding plus 60/4096 of integral drift).
    assert worst <= fixed_vs_float_bound(fixed.kd_q16, ONE_Q15, 2000)
    assert worst < 0.52
    assert abs(measurement - 3000) < 30


def test_gain_mantissas_keep_15_significant_bits():
    for gain_q16 in (0, 1, 66, 32767, 32768, 65535, 65536, 524288, 1234567, GAIN_LIMIT_Q16,
                     -1234567):
        pid = PIDFixed(gain_q16, gain_q16, gain_q16, -255, 255)
        for value in effective_gains_q16(pid):
            assert abs(pid.kp_mantissa) < 1 << 15
            if abs(gain_q16) < 1 << 15:
                assert value == gain_q16
            else:
                assert abs(value - gain_q16) <= abs(gain_q16) * 2.0 ** -15


def test_from_float_converts_per_second_gains_to_per_sample_q16():
    pid = PIDFixed.from_float(8.0, 0.1, 0.01, 0.01, -255, 255, d_filter_tau_s=0.03)
    assert (pid.kp_q16, pid.ki_q16, pid.kd_q16) == (8 * ONE_Q16, to_fixed(0.001, 16), ONE_Q16)
    assert pid.d_filter_alpha_q15 == to_fixed(0.25, 15)
    seed = PIDFixed.from_per_sample_gains(20, 0, 1.35, -255, 255)
    assert (seed.kp_q16, seed.ki_q16, seed.kd_q16) == (20 * ONE_Q16, 0, to_fixed(1.35, 16))


def test_bad_configuration_is_a_named_error():
    with pytest.raises(ConfigError, match="out_min < out_max"):
        PIDFixed(1, 1, 1, 5, 5)
    with pytest.raises(ConfigError, match="within"):
        PIDFixed(1, 1, 1, -255, OUTPUT_LIMIT + 1)
    with pytest.raises(ConfigError, match="alpha"):
        PIDFixed(1, 1, 1, -255, 255, d_filter_alpha_q15=0)
    with pytest.raises(ConfigError, match="dt_s"):
        PIDFixed.from_float(1, 1, 1, 0, -255, 255)


@PROPERTY
@given(st.integers(0, 40 * ONE_Q16), st.integers(1, 20 * ONE_Q16), st.integers(1, ONE_Q15),
       st.integers(-100000, 100000), st.integers(-ERROR_LIMIT, ERROR_LIMIT),
       st.integers(-ERROR_LIMIT, ERROR_LIMIT))
def test_fixed_setpoint_step_gives_no_derivative_kick(kp_q16, kd_q16, alpha_q15, measurement,
                                                      error, new_error):
    pid = PIDFixed(kp_q16, 0, kd_q16, -4095, 4095, alpha_q15)
    pid.reset(measurement)
    pid.update(measurement + error, measurement)
    output = pid.update(measurement + new_error, measurement)
    assert pid.d_q12 == 0
    p_q12 = pid_module._scaled_term_q12(pid.kp_mantissa, pid.kp_shift, new_error)
    assert output == max(-4095, min(4095, shr_round(p_q12, 12)))


# ---- anti-windup, fixed point ------------------------------------------------
# Stated bound: with an output range containing 0 and the measurement held,
# after any time at a limit the output leaves it within
#     n = max(1, ceil((2049 - |P_q12|) / |increment_q12|))
# steps of the reversed error (2049 Q12 LSB is what shr_round needs to move
# off the limit by one unit); whenever kp*|e| >= 2049/4096 output units, n = 1.

@PROPERTY
@given(st.integers(0, 40 * ONE_Q16), st.integers(1, ONE_Q16), st.integers(0, 20 * ONE_Q16),
       st.integers(-4095, 0), st.integers(1, 4095), st.integers(1, ERROR_LIMIT),
       st.integers(1, ERROR_LIMIT), st.integers(1, 2000), st.booleans(),
       st.integers(-100000, 100000))
def test_fixed_anti_windup_bound(kp_q16, ki_q16, kd_q16, out_min, out_max, error_in,
                                 error_out, saturated_steps, upper, measurement):
    pid = PIDFixed(kp_q16, ki_q16, kd_q16, out_min, out_max)
    pid.reset(measurement)
    sign = 1 if upper else -1
    limit = out_max if upper else out_min
    assume(limit != 0)
    for _ in range(saturated_steps):
        pid.update(measurement + sign * error_in, measurement)
    assume(pid.output == limit)
    p_q12 = abs(pid_module._scaled_term_q12(pid.kp_mantissa, pid.kp_shift, error_out))
    increment_q12 = abs(pid_module._scaled_term_q12(pid.ki_mantissa, pid.ki_shift, error_out))
    assume(p_q12 >= 2049 or increment_q12 > 0)
    bound = 1 if p_q12 >= 2049 else max(1, math.ceil((2049 - p_q12) / increment_q12))
    for step in range(1, bound + 1):
        if pid.update(measurement - sign * error_out, measurement) != limit:
            break
    assert pid.output != limit, "still at the limit after %d steps" % bound


@PROPERTY
@given(st.integers(0, 5 * ONE_Q16), st.integers(0, ONE_Q16 // 4), st.integers(0, ONE_Q16),
       st.integers(-4095, -500), st.integers(500, 4095), st.integers(-400, 400),
       st.lists(st.integers(-100, 100), min_size=1, max_size=20), st.integers(-50, 50))
def test_fixed_manual_to_auto_and_bumpless_gains(kp_q16, ki_q16, kd_q16, out_min, out_max,
                                                 held, measurements, error):
    pid = PIDFixed(kp_q16, ki_q16, kd_q16, out_min, out_max)
    for measurement in measurements:
        pid.update(measurements[0], measurement)
    pid.set_manual(held)
    assert pid.update(0, 12345) == held
    measurement = measurements[-1]
    pid.set_auto(measurement + error, measurement)
    increment = abs(ki_q16 * error) / ONE_Q16
    assert abs(pid.update(measurement + error, measurement) - held) <= 1 + increment
    before = pid.output
    new_kp_q16 = kp_q16 * 2 + ONE_Q16
    probe = PIDFixed(new_kp_q16, 0, 0, out_min, out_max)
    new_p_q12 = pid_module._scaled_term_q12(probe.kp_mantissa, probe.kp_shift, pid.error)
    # The fold is exact while the integral it needs stays inside its clamp.
    needed_q12 = pid.integral_q12 + pid.p_q12 - new_p_q12
    assume(abs(needed_q12) < (min(-out_min, out_max) - 2) * 4096 - abs(ki_q16 * error) // 16)
    pid.set_tunings(new_kp_q16, ki_q16, kd_q16 + 7, True)
    after = pid.update(measurement + error, measurement)
    assert abs(after - before) <= 1 + increment


# ---- every intermediate within +-2**30 --------------------------------------

big_inputs = st.integers(-(1 << 30) + 1, (1 << 30) - 1)
big_gains = st.integers(-(1 << 30) + 1, (1 << 30) - 1)


@settings(deadline=None, max_examples=40)
@given(big_gains, big_gains, big_gains, st.integers(-OUTPUT_LIMIT, 0),
       st.integers(1, OUTPUT_LIMIT), st.integers(1, ONE_Q15), st.booleans(),
       st.lists(st.tuples(big_inputs, big_inputs, st.one_of(st.none(), st.tuples(
           big_gains, big_gains, big_gains, st.booleans()))), min_size=1, max_size=30))
def test_every_intermediate_stays_within_2_pow_30(kp, ki, kd, out_min, out_max, alpha_q15,
                                                  reverse, run):
    # Extreme gains and inputs (beyond the limits, which saturate them): every
    # int local of every line of pid.py and fixed.py, every return value and
    # every int attribute stays inside +-2**30, as MicroPython and C++ need.
    with IntsWithin2Pow30(("pid.py", "fixed.py")):
        pid = PIDFixed(kp, ki, kd, out_min, out_max, alpha_q15, reverse)
        for setpoint, measurement, new_gains in run:
            if new_gains is not None:
                pid.set_tunings(*new_gains)
            pid.update(setpoint, measurement)
        pid.set_manual(out_max)
        pid.update(run[0][0], run[0][1])
        pid.set_auto(run[-1][0], run[-1][1])
        pid.update(run[-1][0], run[-1][1])
    assert_int_attributes_within(pid)
    assert abs(pid.kp_q16) <= GAIN_LIMIT_Q16 and abs(pid.last_measurement) <= INPUT_LIMIT


# ---- golden vectors -----------------------------------------------------------

def load_generator():
    spec = importlib.util.spec_from_file_location(
        "gen_pid_vectors", REPO_ROOT / "tools" / "gen_pid_vectors.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_stored_vectors_are_not_stale():
    generator = load_generator()
    stored = (VECTORS_DIR / "pid_fixed.json").read_text()
    assert stored == generator.render(generator.build_vectors()), (
        "tests/vectors/pid_fixed.json is stale: run python tools/gen_pid_vectors.py")


def test_cpython_replays_the_golden_vectors_bit_identically():
    vectors = json.loads((VECTORS_DIR / "pid_fixed.json").read_text())
    assert vectors["format"] == 1 and len(vectors["cases"]) >= 8
    total = 0
    for case in vectors["cases"]:
        assert replay(case) is None, case["name"]
        total += len(case["steps"])
    assert total > 1500
    # The vectors exercise saturation on both sides and the linear range.
    outputs = [step[-3] for case in vectors["cases"] for step in case["steps"]]
    assert max(outputs) == 1 << 16 and min(outputs) == -(1 << 16)
    assert any(abs(o) < 100 for o in outputs)


def test_both_pids_have_one_face_and_differ_only_in_the_number_format():
    """tunings, set_tunings, components (simple-pid's names) on both; PIDFixed's
    are Q16.16 per sample and Q12 output units, PID's floats per second."""
    float_pid = PID.from_per_sample_gains(8.0, 0.001, 1.0, DT_S, -255, 255)
    fixed = PIDFixed.from_per_sample_gains(8.0, 0.001, 1.0, -255, 255)
    assert fixed.tunings == (8 * ONE_Q16, round(0.001 * ONE_Q16), ONE_Q16)
    assert float_pid.tunings == pytest.approx((8.0, 0.001 / DT_S, 1.0 * DT_S))
    for pid, scale in ((float_pid, 1.0), (fixed, 1 << 12)):
        for measurement in (0, 3, 9, 14):
            output = pid.update(20, measurement)
            p, i, d = pid.components
            assert p == pid.kp * pid.error if pid is float_pid else p == pid.p_q12
            assert abs((p + i + d) / scale - output) <= 0.5 + 1e-9 or output in (-255, 255)
    fixed.tunings = (9 * ONE_Q16, 0, 0)
    float_pid.tunings = (9.0, 0.0, 0.0)
    assert fixed.tunings == (9 * ONE_Q16, 0, 0) and float_pid.tunings == (9.0, 0.0, 0.0)
    fixed.set_tunings(10 * ONE_Q16, 0, 0, bumpless=True)
    float_pid.set_tunings(10.0, 0.0, 0.0, bumpless=True)
    assert fixed.tunings[0] == 10 * ONE_Q16 and float_pid.tunings[0] == 10.0
