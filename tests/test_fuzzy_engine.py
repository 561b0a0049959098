"""The Mamdani engine: ranges, continuity, fixed vs float, no-fire defaults,
evaluating only the rules that can fire, and the seed's 49 grid peaks."""
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzy_strategies import inputs_for, systems
from shared.fuzzy.engine_fixed import FixedEngine, u_to_value, value_to_u
from shared.fuzzy.system import FuzzySystem, Rule, Variable
from shared.fuzzy.terms import FuzzyError, Term
from shared.fuzzy_pid_rules import SET_NAMES, TABLES, build_seed_system

SEED = build_seed_system()
SEED_FIXED = FixedEngine(SEED)
SEED_FIXED_DISCRETE = FixedEngine(SEED, "discrete")
unit = st.floats(-3.0, 3.0)

# Stated bounds (universe units on the seed's [-3, 3] outputs).
FIXED_VS_FLOAT_BOUND = 0.02          # 1/300 of the range: Q15 grades, 4096-step positions
SLOPE_BOUND = 20.0                   # measured worst slope ~17 (a far consequent starting to fire)


def set_centroid(term, low, high, n=60001):
    """The centroid of one set within [low, high], by the trapezoid rule on a dense grid."""
    num = den = 0.0
    for i in range(n):
        x = low + (high - low) * i / (n - 1)
        g = term.grade(x) * (0.5 if i in (0, n - 1) else 1.0)
        num += g * x
        den += g
    return num / den


@settings(max_examples=300, deadline=None)
@given(unit, unit, st.sampled_from(["exact", "discrete"]))
def test_seed_outputs_stay_in_range(e, ec, defuzz):
    for y in SEED.evaluate([e, ec], defuzz):
        assert -3.0 <= y <= 3.0


@settings(max_examples=150, deadline=None)
@given(systems().flatmap(lambda s: st.tuples(st.just(s), inputs_for(s))))
def test_random_systems_stay_in_range_in_float_and_fixed(case):
    system, values = case
    fixed = FixedEngine(system)
    for out, var in zip(system.evaluate(list(values)), system.outputs):
        assert var.low - 1e-9 <= out <= var.high + 1e-9
    for out, var in zip(fixed.evaluate(list(values)), system.outputs):
        assert var.low <= out <= var.high


# Random systems, of each output's range, where the strongest rule fires >= 0.1.
# A weak rule can vanish in Q15 (its input's position is rounded to 1/4096 of
# the range, which moves a grade by up to 0.0012 on these strategies' narrowest
# sets); against a strongest rule of 0.1 that shifts the centroid by at most
# ~1.2 % of the range. Measured worst over 6,000 systems: 0.15 %.
RANDOM_SYSTEM_FIXED_BOUND = 0.02
RANDOM_SYSTEM_MIN_STRENGTH = 0.1


@settings(max_examples=200, deadline=None)
@given(systems().flatmap(lambda s: st.tuples(st.just(s), inputs_for(s))))
def test_fixed_path_stays_within_two_percent_of_the_range_on_random_systems(case):
    system, values = case
    fixed = FixedEngine(system)
    strengths = system.fire(list(values))
    for yf, yx, var, fired in zip(system.evaluate(list(values)), fixed.evaluate(list(values)),
                                  system.outputs, strengths):
        # Where the strongest rule barely fires, the result jumps to the default
        # as its strength reaches 0 (in MATLAB too), and the weak rules that
        # Q15 rounds away weigh more: the bound is stated away from that edge.
        if max(fired) < RANDOM_SYSTEM_MIN_STRENGTH:
            continue
        assert abs(yf - yx) <= RANDOM_SYSTEM_FIXED_BOUND * (var.high - var.low)


@settings(max_examples=300, deadline=None)
@given(unit, unit, st.floats(-0.01, 0.01), st.floats(-0.01, 0.01))
def test_continuity_small_input_step_small_output_change(e, ec, de, dec):
    a = SEED.evaluate([e, ec])
    b = SEED.evaluate([max(-3, min(3, e + de)), max(-3, min(3, ec + dec))])
    step = max(abs(de), abs(dec))
    for ya, yb in zip(a, b):
        assert abs(ya - yb) <= SLOPE_BOUND * step + 1e-9


@settings(max_examples=400, deadline=None)
@given(unit, unit)
def test_fixed_point_exact_stays_within_bound_of_float(e, ec):
    for yf, yx in zip(SEED.evaluate([e, ec]), SEED_FIXED.evaluate([e, ec])):
        assert abs(yf - yx) <= FIXED_VS_FLOAT_BOUND


@settings(max_examples=200, deadline=None)
@given(unit, unit)
def test_fixed_point_discrete_stays_within_bound_of_float(e, ec):
    for yf, yx in zip(SEED.evaluate([e, ec], "discrete"), SEED_FIXED_DISCRETE.evaluate([e, ec])):
        assert abs(yf - yx) <= FIXED_VS_FLOAT_BOUND


@pytest.mark.parametrize("row", range(7))
@pytest.mark.parametrize("col", range(7))
def test_each_grid_peak_gives_the_centroid_of_the_tables_set(row, col):
    e, ec = row - 3.0, col - 3.0
    exact = SEED.evaluate([e, ec], "exact")
    fixed = SEED_FIXED.evaluate([e, ec])
    for j, table in enumerate(TABLES):
        var = SEED.outputs[j]
        term = var.terms[SET_NAMES.index(table[row][col])]
        expected = set_centroid(term, var.low, var.high)
        assert exact[j] == pytest.approx(expected, abs=1e-6)
        assert fixed[j] == pytest.approx(expected, abs=2e-3)


def test_exactly_one_rule_fires_at_a_grid_peak():
    strengths = SEED.fire([1.0, -2.0])
    fired = [(j, k) for j, row in enumerate(strengths) for k, w in enumerate(row) if w > 0]
    assert len(fired) == 3 and all(strengths[j][k] == 1.0 for j, k in fired)


def gappy_system(default=None):
    # Two sets that leave (-1, 1) uncovered on the input: nothing fires there.
    x = Variable("x", -3, 3, [Term("lo", "trimf", (-3, -2, -1)), Term("hi", "trimf", (1, 2, 3))])
    y = Variable("y", 0, 10, [Term("a", "trimf", (0, 2, 4)), Term("b", "trimf", (6, 8, 10))],
                 default=default)
    return FuzzySystem("gappy", [x], [y], [Rule([1], [1]), Rule([2], [2])])


@pytest.mark.parametrize("defuzz", ["exact", "discrete"])
def test_no_rule_fires_gives_the_range_midpoint_like_matlab(defuzz):
    system = gappy_system()
    assert system.evaluate([0.0], defuzz) == [5.0]
    assert FixedEngine(system, defuzz).evaluate([0.0]) == [5.0]


def test_no_rule_fires_gives_the_configured_default():
    system = gappy_system(default=1.25)
    assert system.evaluate([0.0]) == [1.25]
    assert FixedEngine(system).evaluate([0.0]) == pytest.approx([1.25], abs=10 / 4096)


def test_only_rules_that_can_fire_are_evaluated(monkeypatch):
    evaluated = []
    original = FuzzySystem._apply

    def counting(rule, grades, strengths):
        evaluated.append(rule)
        return original(rule, grades, strengths)

    monkeypatch.setattr(FuzzySystem, "_apply", staticmethod(counting))
    SEED.fire([0.3, -1.7])       # E touches 2 sets, EC 2 sets: 4 rules can fire
    assert len(evaluated) == 4
    evaluated.clear()
    SEED.fire([1.0, 0.4])        # E on a peak: 1 set, EC 2 sets
    assert len(evaluated) == 2


def test_discrete_centroid_uses_n_points_like_matlab():
    # By hand: one rule fully fired onto a set; the N-point average over the grid.
    x = Variable("x", 0, 1, [Term("all", "trapmf", (0, 0, 1, 1))])
    y = Variable("y", 0, 10, [Term("ramp", "trimf", (0, 10, 10))])
    system = FuzzySystem("ramp", [x], [y], [Rule([1], [1])])
    for n in (3, 11, 101):
        xs = [10 * i / (n - 1) for i in range(n)]
        expected = sum(x * (x / 10) for x in xs) / sum(x / 10 for x in xs)
        assert system.evaluate([0.5], "discrete", n)[0] == pytest.approx(expected, rel=1e-12)
    assert system.evaluate([0.5], "exact")[0] == pytest.approx(20 / 3, rel=1e-12)


def test_shoulder_sets_hold_full_membership_to_the_end_of_the_universe():
    left = Term("L", "trapmf", (-3, -3, -2, -1))
    assert left.grade(-3.0) == 1.0 and left.grade(-2.5) == 1.0 and left.grade(-1.5) == 0.5
    nb = SEED.inputs[0].terms[0]
    assert nb.grade(-3.0) == 1.0 and nb.grade(-2.5) == 0.5 and nb.grade(-2.0) == 0.0


@pytest.mark.parametrize("shape, params, message", [
    ("gaussmf", (0, 1), "unknown membership function type"),
    ("trimf", (0, 1), "needs 3 parameters"),
    ("trapmf", (0, 2, 1, 3), "non-decreasing"),
])
def test_bad_sets_are_named_errors(shape, params, message):
    with pytest.raises(FuzzyError, match=message):
        Term("bad", shape, params)


def test_a_rule_naming_a_missing_set_is_refused():
    x = Variable("x", 0, 1, [Term("a", "trimf", (0, 0.5, 1))])
    with pytest.raises(FuzzyError, match="rule 1: input 'x' has no set 2"):
        FuzzySystem("s", [x], [x], [Rule([2], [1])])


def test_inputs_outside_the_range_are_clipped():
    assert SEED.evaluate([10.0, -10.0]) == SEED.evaluate([3.0, -3.0])
    assert SEED_FIXED.evaluate([10.0, -10.0]) == SEED_FIXED.evaluate([3.0, -3.0])


def test_positions_round_trip_and_clamp():
    var = SEED.inputs[0]
    for u in (0, 1, 2047, 2048, 4095, 4096):
        assert value_to_u(var, u_to_value(var, u)) == u
    assert value_to_u(var, -7.0) == 0 and value_to_u(var, 7.0) == 4096
    assert not math.isnan(u_to_value(var, 0))


def test_the_fixed_path_refuses_a_set_reaching_far_outside_the_range():
    x = Variable("x", 0, 1, [Term("wide", "trimf", (-10, 0.5, 1))])
    system = FuzzySystem("wide", [x], [x], [Rule([1], [1])])
    assert 0 <= system.evaluate([0.5])[0] <= 1            # the float path takes it
    with pytest.raises(FuzzyError, match="set 'wide' of 'x' reaches"):
        FixedEngine(system)
