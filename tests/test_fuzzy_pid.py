"""The fuzzy self-tuning PID: the gain law, clamping, fixed vs float, and the
built-in seed-fuzzy-pid controller replayed bit-identically under MicroPython."""
import json
import random

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from conftest import VECTORS_DIR, run_micropython
from shared.errors import ConfigError
from shared.fixed import from_fixed
from shared.fuzzy_pid import (SEED_FORWARD_GAINS, FuzzyPID, FuzzyPIDFixed, FuzzyTuning,
                              seed_fuzzy_pid, seed_fuzzy_pid_fixed, seed_tuning)
from shared.fuzzy_pid_uno import seed_fuzzy_pid_uno
from shared.fuzzy_pid_rules import build_seed_system
from shared.pid import PID, PIDFixed

SEED = build_seed_system()
DT_S = 0.01
GAIN_BOUND_IN_DK = 0.02          # the fixed engine's bound, in dK units
OUTPUT_BOUND = 1.5               # PWM units, open loop (measured worst: 0.59)


def test_gains_follow_kp0_plus_dk_times_scale():
    pid = PID(8.0, 0.1, 0.01, DT_S, -255, 255)
    tuning = FuzzyTuning(ke=0.03, kec=0.15, scales=(1.0, 0.05, 0.004),
                         ranges=((0, 100), (0, 100), (0, 100)))
    controller = FuzzyPID(pid, tuning)
    controller.update(50.0, 0.0)                    # e = 50, first step: EC = 0
    d_kp, d_ki, d_kd = SEED.evaluate([1.5, 0.0])
    assert pid.kp == pytest.approx(8.0 + d_kp * 1.0)
    assert pid.ki == pytest.approx(0.1 + d_ki * 0.05)
    assert pid.kd == pytest.approx(0.01 + d_kd * 0.004)
    controller.update(50.0, 10.0)                   # e = 40, EC = 0.15 * -10
    d_kp, d_ki, d_kd = SEED.evaluate([1.2, -1.5])
    assert pid.kp == pytest.approx(8.0 + d_kp)
    assert controller.deltas == pytest.approx([d_kp, d_ki, d_kd])


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.integers(-400, 400), st.integers(-400, 400)), min_size=1,
                max_size=40))
def test_the_pid_only_ever_sees_gains_inside_the_ranges(steps):
    pid = PID(8.0, 0.1, 0.01, DT_S, -255, 255)
    tuning = FuzzyTuning(0.03, 0.15, (2.0, 0.1, 0.01), ((7.0, 9.0), (0.05, 0.12), (0.0, 0.02)))
    fixed = FuzzyPIDFixed(seed_fuzzy_pid_fixed().pid, tuning)
    controller = FuzzyPID(pid, tuning)
    for setpoint, measurement in steps:
        controller.update(setpoint, measurement)
        fixed.update(setpoint, measurement)
        assert 7.0 <= pid.kp <= 9.0 and 0.05 <= pid.ki <= 0.12 and 0.0 <= pid.kd <= 0.02
        kp, ki, kd = (from_fixed(g, 16) for g in (fixed.pid.kp_q16, fixed.pid.ki_q16,
                                                  fixed.pid.kd_q16))
        q = 2.0 ** -16                        # the ranges themselves are rounded to Q16
        assert 7.0 - q <= kp <= 9.0 + q and 0.05 - q <= ki <= 0.12 + q and -q <= kd <= 0.02 + q


def test_fixed_path_tracks_the_float_path():
    tuning = seed_fuzzy_pid_fixed().tuning
    bounds = [GAIN_BOUND_IN_DK * s + 2.0 ** -15 for s in tuning.scales]
    worst = [0.0] * 4
    for run in range(60):
        rng = random.Random(run)
        floating, fixed = seed_fuzzy_pid(dt_s=DT_S), seed_fuzzy_pid_fixed()
        measurement, setpoint = 0, 0
        for k in range(100):
            if k % 25 == 0:
                setpoint = rng.choice([0, 50, 100, -80])
            measurement += rng.randint(-15, 15)
            out_float = floating.update(setpoint, measurement)
            out_fixed = fixed.update(setpoint, measurement)
            float_gains = (floating.pid.kp, floating.pid.ki * DT_S, floating.pid.kd / DT_S)
            for g in range(3):
                worst[g] = max(worst[g], abs(float_gains[g] - from_fixed(fixed.gains_q16[g], 16)))
            worst[3] = max(worst[3], abs(out_float - out_fixed))
    assert all(w <= b for w, b in zip(worst, bounds)), (worst, bounds)
    assert worst[3] <= OUTPUT_BOUND


def test_first_step_has_no_ec_spike_and_reset_restores_the_base_gains():
    controller = seed_fuzzy_pid_fixed()
    controller.update(100, 0)
    assert controller.inputs_u[1] == 2048            # EC = 0 on the first step
    controller.update(100, 50)
    assert controller.inputs_u[1] != 2048
    controller.reset(0)
    assert (controller.pid.kp_q16, controller.pid.ki_q16, controller.pid.kd_q16) == \
        controller.base_gains_q16
    controller.update(100, 0)
    assert controller.inputs_u[1] == 2048


def test_large_errors_saturate_onto_the_universe_edge():
    controller = seed_fuzzy_pid_fixed()
    controller.update(10 ** 8, -10 ** 8)
    assert controller.inputs_u[0] == 4096


@pytest.mark.parametrize("kwargs, message", [
    (dict(ke=0, kec=1, scales=(1, 1, 1), ranges=((0, 1),) * 3), "must be finite and > 0"),
    (dict(ke=float("nan"), kec=1, scales=(1, 1, 1), ranges=((0, 1),) * 3), "must be finite"),
    (dict(ke=1, kec=float("inf"), scales=(1, 1, 1), ranges=((0, 1),) * 3), "must be finite"),
    (dict(ke=1, kec=1, scales=(1, float("nan"), 1), ranges=((0, 1),) * 3), "ki scale"),
    (dict(ke=1, kec=1, scales=(1, 1, 1), ranges=((0, float("inf")), (0, 1), (0, 1))),
     "kp range"),
    (dict(ke=1, kec=1, scales=(1, 1), ranges=((0, 1),) * 3), "needs 3 scales"),
    (dict(ke=1, kec=1, scales=(1, 1, 1), ranges=((0, 1), (2, 1), (0, 1))), "ki range"),
])
def test_bad_tuning_is_a_config_error(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        FuzzyTuning(**kwargs)


def test_around_refuses_a_zero_error_range():
    with pytest.raises(ConfigError, match="error_max and error_step_max"):
        FuzzyTuning.around((8, 0.001, 1), 0, 20)


def test_gains_beyond_the_fixed_point_limit_are_refused():
    tuning = FuzzyTuning(0.03, 0.15, (1000, 0.1, 1), ((0, 1e5), (0, 1), (0, 2)))
    with pytest.raises(ConfigError, match="beyond the fixed-point limit"):
        FuzzyPIDFixed(seed_fuzzy_pid_fixed().pid, tuning)


def test_a_universe_without_zero_maps_errors_like_the_float_path():
    from shared.fuzzy.fis import read_fis, write_fis
    text = write_fis(SEED).replace("[Input1]\nName='E'\nRange=[-3 3]",
                                   "[Input1]\nName='E'\nRange=[-1 5]")
    shifted = read_fis(text)
    tuning = seed_fuzzy_pid_fixed().tuning
    floating = FuzzyPID(PID.from_per_sample_gains(8, 0.001, 1, DT_S, -255, 255),
                        FuzzyTuning.around((8, 0.1, 0.01), 100, 20), system=shifted)
    fixed = FuzzyPIDFixed(seed_fuzzy_pid_fixed().pid, tuning, system=shifted)
    fixed.update(50, 0)                         # E = 1.5: 5/12 of the way along [-1, 5]
    assert fixed.inputs_u[0] == pytest.approx(4096 * (1.5 + 1) / 6, abs=1)
    floating.update(50.0, 0.0)
    assert from_fixed(fixed.gains_q16[0], 16) == pytest.approx(floating.pid.kp, abs=0.03)


def test_zero_far_outside_a_universe_is_refused_by_the_fixed_path():
    from shared.fuzzy.system import FuzzySystem, Variable
    from shared.fuzzy.terms import Term
    far = Variable("E", 1000, 1006, [Term(t.name, "trimf", [p + 1003 for p in t.params])
                                     for t in SEED.inputs[0].terms])
    system = FuzzySystem("far", [far, SEED.inputs[1]], SEED.outputs, SEED.rules)
    with pytest.raises(ConfigError, match="0 lies more than one range-width outside"):
        FuzzyPIDFixed(seed_fuzzy_pid_fixed().pid, seed_fuzzy_pid_fixed().tuning, system=system)


@pytest.mark.parametrize("make", [seed_fuzzy_pid_fixed, seed_fuzzy_pid, seed_tuning,
                                  seed_fuzzy_pid_uno])
def test_unknown_axis_is_a_config_error(make):
    with pytest.raises(ConfigError, match="unknown axis 'sideways' \\(use forward or steering\\)"):
        make("sideways")


def replay(steps, controller):
    for setpoint, measurement, output, kp, ki, kd in steps:
        assert controller.update(setpoint, measurement) == output
        assert list(controller.gains_q16) == [kp, ki, kd]


def test_cpython_replays_the_controller_vectors():
    data = json.loads((VECTORS_DIR / "fuzzy_pid_fixed.json").read_text())
    assert len(data["runs"]) == 5
    for run in data["runs"]:
        replay(run["steps"], seed_fuzzy_pid_fixed(run["axis"]))


MICROPYTHON_REPLAY = """
import gc, json
from shared.fuzzy_pid import seed_fuzzy_pid_fixed
with open('tests/vectors/fuzzy_pid_fixed.json') as f:
    data = json.load(f)
def replay(steps, controller):
    bad = 0
    for s in steps:
        out = controller.update(s[0], s[1])
        g = controller.gains_q16
        if out != s[2] or g[0] != s[3] or g[1] != s[4] or g[2] != s[5]:
            bad += 1
    return bad
def drive(controller, steps):
    for s in steps:
        controller.update(s[0], s[1])
def allocated(controller, steps):
    gc.collect()
    before = gc.mem_alloc()
    drive(controller, steps)
    return gc.mem_alloc() - before
total = 0
bad = 0
for run in data['runs']:
    bad += replay(run['steps'], seed_fuzzy_pid_fixed(run['axis']))
    total += len(run['steps'])
controller = seed_fuzzy_pid_fixed()
steps = data['runs'][0]['steps']
drive(controller, steps)
allocated(controller, steps)
print('STEPS', total, 'MISMATCHES', bad, 'ALLOC', allocated(controller, steps))
"""


def test_micropython_replays_the_controller_bit_identically_without_allocating(micropython):
    result = run_micropython(micropython, MICROPYTHON_REPLAY)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "STEPS 750 MISMATCHES 0 ALLOC 0" in result.stdout, result.stdout


@settings(max_examples=40, deadline=None)
@example("forward", [(2 ** 29 - 1, -(2 ** 29 - 1)), (-(2 ** 29 - 1), 2 ** 29 - 1)])
@example("steering", [(536870912, -536870912)])
@given(st.sampled_from(["forward", "steering"]),
       st.lists(st.tuples(st.integers(-(1 << 29), 1 << 29), st.integers(-(1 << 29), 1 << 29)),
                min_size=1, max_size=25))
def test_every_intermediate_of_the_fixed_fuzzy_pid_stays_within_2_pow_30(axis, run):
    # Extreme setpoints and measurements (saturated inside): every int local of
    # fuzzy_pid.py, the fixed engine, pid.py and fixed.py stays inside +-2**30.
    from int_range import IntsWithin2Pow30, assert_int_attributes_within
    controller = seed_fuzzy_pid_fixed(axis)
    with IntsWithin2Pow30(("fuzzy_pid.py", "engine_fixed.py", "pid.py", "fixed.py")):
        for setpoint, measurement in run:
            controller.update(setpoint, measurement)
    assert_int_attributes_within(controller)
    assert_int_attributes_within(controller.pid)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 4096), st.integers(0, 4096), st.sampled_from(["exact", "discrete"]))
def test_every_intermediate_of_the_fixed_engine_stays_within_2_pow_30(e_u, ec_u, defuzz):
    from int_range import IntsWithin2Pow30
    from shared.fuzzy.engine_fixed import FixedEngine
    engine = FixedEngine(SEED, defuzz, 128 if defuzz == "discrete" else 101)
    out = [0, 0, 0]
    with IntsWithin2Pow30(("engine_fixed.py", "fixed.py")):
        engine.evaluate_u([e_u, ec_u], out)


def mirrored_pair(path, reverse):
    kp, ki, kd = SEED_FORWARD_GAINS
    if path == "float":
        pid = PID.from_per_sample_gains(kp, ki, kd, 0.01, -255, 255, reverse=reverse)
        return FuzzyPID(pid, FuzzyTuning.around(pid.tunings, 100, 20))
    pid = PIDFixed.from_per_sample_gains(kp, ki, kd, -255, 255, reverse=reverse)
    return FuzzyPIDFixed(pid, FuzzyTuning.around((kp, ki, kd), 100, 20))


@pytest.mark.parametrize("path", ["float", "fixed"])
def test_a_reverse_acting_loop_feeds_its_tuner_the_error_its_pid_sees(path):
    """Reverse acting (more output lowers the measurement): the PID's error is
    measurement - setpoint, and the tuner must see that error too. So on
    (setpoint, measurement) it runs exactly as a direct-acting loop does on
    (-setpoint, -measurement), retuned gains included."""
    reverse, direct = mirrored_pair(path, True), mirrored_pair(path, False)
    steps = [(100, 0), (100, 20), (100, 55), (100, 90), (100, 112), (100, 104), (40, 98),
             (40, 60), (40, 35)]
    for setpoint, measurement in steps:
        assert reverse.update(setpoint, measurement) == direct.update(-setpoint, -measurement)
        assert reverse.pid.tunings == direct.pid.tunings
