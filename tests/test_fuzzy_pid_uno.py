"""The Uno's integer fuzzy-PID path (shared/fuzzy/uniform.py, shared/fuzzy_pid_uno.py):
the closed-form centroid against the float exact centroid, refusal of other
systems, the +-2**30 and int16 ranges, golden vectors on CPython and under the
real micropython binary, which also allocates nothing per step."""
import json
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import REPO_ROOT, VECTORS_DIR, run_micropython
from fuzzy_uno_vector_replay import replay_case, replay_centroid
from int_range import IntsWithin2Pow30
from shared.errors import ConfigError
from shared.fuzzy.system import FuzzySystem, Rule, Variable
from shared.fuzzy.terms import Term
from shared.fuzzy.uniform import (AREA_MAX_Q13, AREA_MIN_Q13, RECIP_Q28, NotUniformError,
                                  UniformCentroid)
from shared.fixed import to_fixed
from shared.fuzzy_pid import (SEED_ERROR_MAX_TICKS, SEED_ERROR_STEP_MAX_TICKS, FuzzyTuning,
                              seed_fuzzy_pid_fixed, seed_gains)
from shared.fuzzy_pid_rules import build_seed_system
from shared.fuzzy_pid_uno import (INPUT_Q16_MAX, INPUT_Q16_MIN, FuzzyPIDUno, seed_fuzzy_pid_uno,
                                  uno_controller)
from shared.pid_uno import GAIN_FRACTION_BITS, GAIN_MAX_Q16, mantissa_from_q16

VECTORS = VECTORS_DIR / "fuzzy_pid_uno.json"
SEED = build_seed_system()
BOUND_PERCENT = 0.5               # of each output's range (issue 8)
INT16 = (-(1 << 15), (1 << 15) - 1)


def uniform_variable(name, low, high, n):
    h = (high - low) / (n - 1)
    terms = [Term("S%d" % k, "trimf", (low + (k - 1) * h, low + k * h, low + (k + 1) * h))
             for k in range(n)]
    return Variable(name, low, high, terms)


def uniform_system(n_e, n_ec, outputs, seed=1):
    """A uniform system with a full rule grid and pseudo-random consequents."""
    inputs = [uniform_variable("E", -2.0, 1.0, n_e), uniform_variable("EC", 0.0, 5.0, n_ec)]
    outs = [uniform_variable(name, low, high, n) for name, low, high, n in outputs]
    rules = []
    state = seed
    for i in range(n_e):
        for m in range(n_ec):
            consequent = []
            for var in outs:
                state = (1103515245 * state + 12345) & 0x7FFFFFFF
                consequent.append(1 + (state >> 8) % len(var.terms))
            rules.append(Rule([i + 1, m + 1], consequent))
    return FuzzySystem("uniform-test", inputs, outs, rules)


def worst_percent(system, points):
    """The largest |closed form - float exact centroid|, as % of each output's range."""
    centroid = UniformCentroid(system)
    out = [0] * len(system.outputs)
    worst = [0.0] * len(system.outputs)
    e_var, ec_var = system.inputs
    for ye, yec in points:
        centroid.evaluate_q12(ye, yec, out)
        x = [e_var.low + centroid.input_steps[0] * ye / 4096,
             ec_var.low + centroid.input_steps[1] * yec / 4096]
        expected = system.evaluate(x, "exact")
        for j, var in enumerate(system.outputs):
            error = abs(centroid.output_value(j, out[j]) - expected[j])
            worst[j] = max(worst[j], 100 * error / (var.high - var.low))
    return worst


TOP = 6 * 4096
positions = st.lists(st.tuples(st.integers(0, TOP), st.integers(0, TOP)),
                     min_size=100, max_size=100)


@settings(max_examples=200, deadline=None)          # 200 x 100 = 20,000 inputs
@given(positions)
def test_closed_form_is_within_half_a_percent_of_the_exact_centroid(points):
    assert max(worst_percent(SEED, points)) <= BOUND_PERCENT


errors = st.lists(st.tuples(st.integers(-130, 130), st.integers(-30, 30)),
                  min_size=100, max_size=100)


@settings(max_examples=200, deadline=None)          # 20,000 (e, change) pairs in ticks
@given(errors)
def test_controller_deltas_are_within_half_a_percent_from_ticks(pairs):
    """End to end: integer error and change in ticks, through the input mapping
    and the closed form, against the float exact centroid at ke*e and kec*change,
    with ke and kec as the controller holds them (whole Q12 steps per tick: the
    wire's ke of 0.03 is held as 123 / 4096, 0.1 % off; docs/protocol.md)."""
    controller = seed_fuzzy_pid_uno("forward")
    ke, kec = (m / 4096.0 for m in controller.input_m)
    tuning = FuzzyTuning.around(seed_gains("forward"), SEED_ERROR_MAX_TICKS,
                                SEED_ERROR_STEP_MAX_TICKS)
    assert abs(ke - tuning.ke) <= 0.5 / 4096 and abs(kec - tuning.kec) <= 0.5 / 4096
    for e, change in pairs:
        controller.reset(0)
        controller.update(0, -(e - change))          # first step: error e - change
        controller.update(0, -e)                     # error e, change `change`
        expected = SEED.evaluate([ke * e, kec * change], "exact")
        for g in range(3):
            j = controller.order[g]
            got = controller.centroid.output_value(j, controller.offsets_q12[j])
            assert abs(got - expected[j]) <= BOUND_PERCENT / 100 * 6, (e, change, g)


@pytest.mark.parametrize("n_e, n_ec, outputs", [
    (2, 2, [("a", -1.0, 1.0, 2)]),
    (3, 5, [("a", 0.0, 10.0, 4), ("b", -3.0, 3.0, 7)]),
    (8, 6, [("a", -5.0, 2.0, 8), ("b", 0.0, 1.0, 3), ("c", -1.0, 1.0, 15)]),
    (15, 15, [("a", -7.0, 7.0, 15)]),
])
def test_any_uniform_partition_is_within_the_bound(n_e, n_ec, outputs):
    system = uniform_system(n_e, n_ec, outputs)
    top_e = (n_e - 1) * 4096
    top_ec = (n_ec - 1) * 4096
    state = 7
    points = [(0, 0), (top_e, top_ec), (0, top_ec), (top_e, 0)]
    for _ in range(3000):
        state = (1664525 * state + 1013904223) & 0xFFFFFFFF
        points.append(((state >> 4) % (top_e + 1), (state >> 12) % (top_ec + 1)))
    assert max(worst_percent(system, points)) <= BOUND_PERCENT


def test_measured_bound_over_a_dense_grid_is_far_inside_the_limit():
    """Every 37th Q12 position on both axes (over 440,000 points would be slow):
    the closed form's own error, at the same input, stays below 0.05 %."""
    points = [(ye, yec) for ye in range(0, TOP + 1, 37 * 13) for yec in range(0, TOP + 1, 37)]
    assert max(worst_percent(SEED, points)) < 0.05


def test_the_reciprocal_division_is_within_2_lsb_of_exact():
    """2048 * moment / area over every reachable area (step 3) and offsets up to
    the range's end (|offset| <= 3 steps for 7 sets): within 2 Q12 LSB."""
    assert len(RECIP_Q28) == 65 and RECIP_Q28[0] == 16384 and RECIP_Q28[-1] == 8192
    from shared.fuzzy.uniform import _divide
    worst = 0.0
    for area in range(AREA_MIN_Q13, AREA_MAX_Q13 + 1, 3):
        for moment in (6 * area, -6 * area, area, 3, -area // 2, 5 * area + 7):
            worst = max(worst, abs(_divide(moment, area) - 2048 * moment / area))
    assert worst <= 2.0


# -- refusal ------------------------------------------------------------------------------
def _seed_with(variable_index, terms):
    system = build_seed_system()
    variables = system.inputs + system.outputs
    var = variables[variable_index]
    replaced = Variable(var.name, var.low, var.high, terms)
    inputs = [replaced if i == variable_index else v for i, v in enumerate(system.inputs)]
    outputs = [replaced if i + 2 == variable_index else v
               for i, v in enumerate(system.outputs)]
    return FuzzySystem("not-uniform", inputs, outputs, system.rules)


def _seven(shift_peak=0.0, plateau=False, wide=False):
    terms = []
    for k in range(7):
        p = -3.0 + k
        if k == 3:
            p += shift_peak
        if plateau and k == 3:
            terms.append(Term("S%d" % k, "trapmf", (p - 1, p - 0.1, p + 0.1, p + 1)))
        elif wide and k == 3:
            terms.append(Term("S%d" % k, "trimf", (p - 1.5, p, p + 1.5)))
        else:
            terms.append(Term("S%d" % k, "trimf", (p - 1, p, p + 1)))
    return terms


@pytest.mark.parametrize("index, terms, words", [
    (0, _seven(shift_peak=0.25), "not the triangle"),
    (1, _seven(plateau=True), "plateau"),
    (2, _seven(wide=True), "not the triangle"),
    (4, _seven(shift_peak=-0.5), "not the triangle"),
])
def test_refuses_partitions_that_are_not_uniform(index, terms, words):
    system = _seed_with(index, terms)
    with pytest.raises(NotUniformError, match=words) as caught:
        UniformCentroid(system)
    assert "not-uniform" in str(caught.value)            # it names the system
    assert isinstance(caught.value, ConfigError)
    with pytest.raises(NotUniformError):
        FuzzyPIDUno(-255, 255, system)


def test_refuses_rule_bases_that_are_not_a_full_grid_of_and_rules():
    base = build_seed_system()

    def variant(rules):
        return FuzzySystem("bad-rules", base.inputs, base.outputs, rules)

    rules = list(base.rules)
    with pytest.raises(NotUniformError, match="no rule for the pair"):
        UniformCentroid(variant(rules[:-1]))
    with pytest.raises(NotUniformError, match="repeats the pair"):
        UniformCentroid(variant(rules + [Rule([1, 1], [1, 1, 1])]))
    with pytest.raises(NotUniformError, match="AND rule of weight 1"):
        UniformCentroid(variant(rules[:-1] + [Rule([7, 7], [1, 1, 1], 0.5)]))
    with pytest.raises(NotUniformError, match="AND rule of weight 1"):
        UniformCentroid(variant(rules[:-1] + [Rule([7, 7], [1, 1, 1], 1.0, "or")]))
    with pytest.raises(NotUniformError, match="NOT or a don't-care"):
        UniformCentroid(variant(rules[:-1] + [Rule([7, 0], [1, 1, 1])]))
    with pytest.raises(NotUniformError, match="names no set"):
        UniformCentroid(variant(rules[:-1] + [Rule([7, 7], [1, 0, 1])]))


def test_refuses_too_many_sets_and_other_input_counts():
    with pytest.raises(NotUniformError, match="16 sets"):
        UniformCentroid(uniform_system(16, 3, [("a", 0.0, 1.0, 3)]))
    system = build_seed_system()
    one_input = FuzzySystem("one-input", system.inputs[:1], system.outputs,
                            [Rule([1], [1, 1, 1])])
    with pytest.raises(NotUniformError, match="1 inputs"):
        UniformCentroid(one_input)


# -- ranges ---------------------------------------------------------------------------------
def test_every_step_keeps_ints_within_2_pow_30_and_the_documented_int16_ranges():
    data = json.loads(VECTORS.read_text())
    areas = []

    def watch(frame, event, arg):
        if event == "call" and frame.f_code.co_name == "_divide":
            areas.append((frame.f_locals["area"], frame.f_locals["moment"]))
        return None

    for case in data["cases"]:
        c = case["config"]
        controller = uno_controller(c["pwm_limit"], c["gains_q16"], c["ke_q16"], c["kec_q16"],
                                    c["scales_q16"], c["fuzzy"])
        old = sys.gettrace()
        with IntsWithin2Pow30(("uniform.py", "fuzzy_pid_uno.py", "pid_uno.py", "pid.py", "fixed.py")):
            tracer = sys.gettrace()

            def both(frame, event, arg):
                watch(frame, event, arg)
                return tracer(frame, event, arg)
            sys.settrace(both)
            for step in case["steps"]:
                if step[0] == "configure":
                    controller.configure_q16(step[1:4], step[4], step[5], step[6:9], step[9],
                                             step[10])
                if step[0] == "update":
                    controller.update(step[1], step[2])
                    for value in (controller.offsets_q12 + controller.gains
                                  + [controller.error, controller.delta, controller.output]):
                        assert INT16[0] <= value <= INT16[1]
        sys.settrace(old)
    assert areas
    c = (7 - 1) / 2
    for area, moment in areas:
        assert AREA_MIN_Q13 <= area <= AREA_MAX_Q13
        assert abs(moment) <= 2 * c * area             # the centroid lies in the range


def test_area_bounds_hold_over_every_cell_corner_and_centre():
    centroid = UniformCentroid(build_seed_system())
    from shared.fuzzy import uniform
    seen = []
    original = uniform._divide

    def spy(moment, area):
        seen.append(area)
        return original(moment, area)
    uniform._divide = spy
    try:
        out = [0, 0, 0]
        for ye in range(0, TOP + 1, 128):
            for yec in range(0, TOP + 1, 128):
                centroid.evaluate_q12(ye, yec, out)
    finally:
        uniform._divide = original
    assert AREA_MIN_Q13 <= min(seen) and max(seen) <= AREA_MAX_Q13


# -- the controller -----------------------------------------------------------------------
def test_tracks_the_general_fixed_path_closely():
    """Same law as FuzzyPIDFixed (gains, PID), another centroid: the PWM agrees."""
    for axis in ("forward", "steering"):
        uno = seed_fuzzy_pid_uno(axis)
        fixed = seed_fuzzy_pid_fixed(axis)
        measurement = 0
        worst = 0
        for k in range(400):
            setpoint = (2000, -500, 300, 0)[k // 100]
            a = uno.update(setpoint, measurement)
            b = fixed.update(setpoint, measurement)
            worst = max(worst, abs(a - b))
            measurement += (a * 40) // 256
        assert worst <= 2, (axis, worst)


def test_interface_and_bumpless_gain_change():
    controller = seed_fuzzy_pid_uno("forward")
    output = controller.update(50, 0)
    assert isinstance(output, int) and -255 <= output <= 255
    controller.update(50, 10)
    total = controller.p_q16 + controller.integral_q16 + controller.d_q16
    controller.set_gain_mantissas(2560, 100, 300)         # bumpless by default
    assert controller.p_q16 + controller.integral_q16 + controller.d_q16 == pytest.approx(
        total, abs=2)
    assert controller.base_m == [2560, 100, 300]
    controller.set_gain_mantissas(9000, 0, 0)              # clamped to kp's reach [4, 12]
    assert controller.base_m[0] == controller.max_m[0] == 8 * 256 + 3 * controller.slope_m[0]
    assert 12 * 256 - 3 <= controller.max_m[0] <= 12 * 256 + 3
    controller.set_gain_mantissas(2560, 100, 300)
    controller.set_manual(77)
    assert controller.update(50, 20) == 77
    controller.set_auto(50, 20)
    assert controller.p_q16 + controller.integral_q16 == 77 << 16
    controller.reset(5)
    assert controller.output == 0 and controller.integral_q16 == 0


def test_gain_formats_are_fixed_and_the_ranges_refused_whole():
    """Every gain at its fixed binary point, whatever its value: a configuration
    outside what the formats hold is refused and changes nothing."""
    assert GAIN_FRACTION_BITS == (8, 16, 8)
    forward = seed_fuzzy_pid_uno("forward")
    kp_q16, ki_q16, kd_q16 = (to_fixed(g, 16) for g in seed_gains("forward"))
    assert forward.base_m == [mantissa_from_q16(kp_q16, 0), mantissa_from_q16(ki_q16, 1),
                              mantissa_from_q16(kd_q16, 2)] == [2048, 66, 256]
    before = (list(forward.base_m), list(forward.min_m), list(forward.max_m),
              list(forward.input_m), forward.fuzzy)
    for gains, ke, kec, scales in (((GAIN_MAX_Q16[0] + 1, 0, 0), 8, 8, (0, 0, 0)),
                                   ((0, GAIN_MAX_Q16[1] + 1, 0), 8, 8, (0, 0, 0)),
                                   ((0, 0, 0), INPUT_Q16_MIN - 1, 8, (0, 0, 0)),
                                   ((0, 0, 0), 8, INPUT_Q16_MAX + 1, (0, 0, 0)),
                                   ((0, 0, 0), 8, 8, (0, 0, -1))):
        with pytest.raises(ConfigError, match="outside"):
            forward.configure_q16(gains, ke, kec, scales, False)
        assert (forward.base_m, forward.min_m, forward.max_m, forward.input_m,
                forward.fuzzy) == before
    top = FuzzyPIDUno(-255, 255)
    top.configure_q16(GAIN_MAX_Q16, INPUT_Q16_MAX, INPUT_Q16_MAX, GAIN_MAX_Q16, True)
    assert top.base_m == [32767, 32767, 32767] and top.input_m == [32767, 32767]


# -- golden vectors -------------------------------------------------------------------------
def test_vectors_are_not_stale():
    result = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "gen_fuzzy_uno_vectors.py"),
                             "--check"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


def test_cpython_replays_the_vectors():
    data = json.loads(VECTORS.read_text())
    assert replay_centroid(data["centroid"]) == (len(data["centroid"]), 0)
    assert len(data["cases"]) >= 8
    for case in data["cases"]:
        assert replay_case(case) is None, case["name"]


MICROPYTHON_SCRIPT = r"""
import gc, json, sys
sys.path.append("tests")
from fuzzy_uno_vector_replay import replay_case, replay_centroid
from shared.fuzzy_pid_uno import seed_fuzzy_pid_uno
with open("tests/vectors/fuzzy_pid_uno.json") as f:
    data = json.load(f)
checked, mismatches = replay_centroid(data["centroid"])
print("CENTROID", checked, mismatches)
bad = 0
for case in data["cases"]:
    problem = replay_case(case)
    if problem:
        bad += 1
        print("MISMATCH", case["name"], problem)
print("CASES", len(data["cases"]), bad)

steps = []
for case in data["cases"]:
    for step in case["steps"]:
        if step[0] == "update":
            steps.append(step[1])
            steps.append(step[2])
controllers = [seed_fuzzy_pid_uno("forward"), seed_fuzzy_pid_uno("steering", 1000)]
for c in controllers:
    for i in range(0, 200, 2):
        c.update(steps[i], steps[i + 1])
gc.collect()
gc.disable()
before = gc.mem_alloc()
n = 0
for c in controllers:
    for i in range(0, len(steps), 2):
        c.update(steps[i], steps[i + 1])
        n += 1
    c.set_gain_mantissas(20000, 100, 20000, True)
    c.set_manual(3)
    c.update(1, 2)
    c.set_auto(1, 2)
    c.reset(0)
after = gc.mem_alloc()
gc.enable()
print("ALLOC", after - before, n)
x = []
gc.collect()
gc.disable()
before = gc.mem_alloc()
for i in range(100):
    x.append((i, i + 1))
print("TUPLE", gc.mem_alloc() - before)
gc.enable()
"""


def test_micropython_replays_bit_identically_and_allocates_nothing(micropython):
    result = run_micropython(micropython, MICROPYTHON_SCRIPT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "MISMATCH" not in result.stdout, result.stdout
    lines = dict(line.split(" ", 1) for line in result.stdout.splitlines() if " " in line)
    data = json.loads(VECTORS.read_text())
    assert lines["CENTROID"] == "%d 0" % len(data["centroid"])
    assert lines["CASES"] == "%d 0" % len(data["cases"])
    allocated, steps = (int(v) for v in lines["ALLOC"].split())
    assert allocated == 0 and steps > 1000
    assert int(lines["TUPLE"]) > 0                     # the measurement can see allocation
