"""Our engine against scikit-fuzzy on the same sets and rules.

exact mode    vs skfuzzy.control.ControlSystemSimulation (segment integration
              of the aggregate on a 601-point universe), 500 seeded inputs;
discrete mode vs a 101-point weighted average of the aggregate that
              scikit-fuzzy's own membership functions build.
"""
import random

import pytest

from conftest import require_module

np = require_module("numpy", "dev.py installs it")
skfuzzy = require_module("skfuzzy", "the reference (dev.py installs scikit-fuzzy)")
from skfuzzy import control as ctrl  # noqa: E402

from shared.fuzzy_pid_rules import OUTPUT_NAMES, SET_NAMES, TABLES, build_seed_system  # noqa: E402

SEED = build_seed_system()
EXACT_TOLERANCE = 1e-4      # skfuzzy samples 601 points; kinks between samples cost ~3e-5
DISCRETE_TOLERANCE = 1e-9   # the same 101 points: only float rounding differs
N_INPUTS = 500


def sk_mf(universe, term):
    if term.shape == "trimf":
        return skfuzzy.trimf(universe, term.params)
    return skfuzzy.trapmf(universe, term.params)


def seed_simulation(points):
    universe = np.linspace(-3, 3, points)
    e, ec = ctrl.Antecedent(universe, "E"), ctrl.Antecedent(universe, "EC")
    outputs = [ctrl.Consequent(universe, name) for name in OUTPUT_NAMES]
    for var, ours in zip([e, ec] + outputs, SEED.inputs + SEED.outputs):
        for term in ours.terms:
            var[term.name] = sk_mf(universe, term)
    rules = [ctrl.Rule(e[SET_NAMES[r]] & ec[SET_NAMES[c]],
                       tuple(out[table[r][c]] for out, table in zip(outputs, TABLES)))
             for r in range(7) for c in range(7)]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)


def random_inputs(n, seed):
    rng = random.Random(seed)
    return [(rng.uniform(-3, 3), rng.uniform(-3, 3)) for _ in range(n)]


def test_exact_centroid_matches_scikit_fuzzy_control():
    simulation = seed_simulation(601)
    worst = 0.0
    for e, ec in random_inputs(N_INPUTS, 2026):
        simulation.input["E"] = e
        simulation.input["EC"] = ec
        simulation.compute()
        ours = SEED.evaluate([e, ec], "exact")
        for name, y in zip(OUTPUT_NAMES, ours):
            worst = max(worst, abs(simulation.output[name] - y))
    assert worst <= EXACT_TOLERANCE


def test_discrete_centroid_matches_a_101_point_weighted_average():
    universe = np.linspace(-3, 3, 101)
    worst = 0.0
    for e, ec in random_inputs(N_INPUTS, 7):
        strengths = SEED.fire([e, ec])
        ours = SEED.evaluate([e, ec], "discrete", 101)
        for j, var in enumerate(SEED.outputs):
            aggregate = np.zeros_like(universe)
            for w, term in zip(strengths[j], var.terms):
                aggregate = np.fmax(aggregate, np.fmin(w, sk_mf(universe, term)))
            reference = float(np.sum(universe * aggregate) / np.sum(aggregate))
            worst = max(worst, abs(reference - ours[j]))
    assert worst <= DISCRETE_TOLERANCE


def test_rule_strengths_match_scikit_fuzzy_memberships():
    # Fuzzification, min-AND and max-aggregation checked on their own: every
    # output set's strength is the max over its rules of min(grade E, grade EC),
    # with the grades from skfuzzy's interp_membership.
    universe = np.linspace(-3, 3, 6001)
    for e, ec in random_inputs(100, 11):
        strengths = SEED.fire([e, ec])
        expected = [[0.0] * 7 for _ in TABLES]
        for r in range(7):
            for c in range(7):
                ge = skfuzzy.interp_membership(universe, sk_mf(universe, SEED.inputs[0].terms[r]), e)
                gc = skfuzzy.interp_membership(universe, sk_mf(universe, SEED.inputs[1].terms[c]), ec)
                for j, table in enumerate(TABLES):
                    k = SET_NAMES.index(table[r][c])
                    expected[j][k] = max(expected[j][k], min(ge, gc))
        for j in range(len(TABLES)):
            assert strengths[j] == pytest.approx(expected[j], abs=1e-9)
