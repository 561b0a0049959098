"""Hypothesis strategies: random Mamdani systems of trimf/trapmf sets and rules."""
from hypothesis import strategies as st

from shared.fuzzy.system import FuzzySystem, Rule, Variable
from shared.fuzzy.terms import Term


@st.composite
def terms(draw, low, high, count):
    span = high - low
    result = []
    for k in range(count):
        centre = low + span * (k + draw(st.floats(0.2, 0.8))) / count
        half = span * draw(st.floats(0.6, 1.6)) / count
        if draw(st.booleans()):
            result.append(Term(f"T{k}", "trimf", (centre - half, centre, centre + half)))
        else:
            flat = half * draw(st.floats(0.05, 0.6))
            result.append(Term(f"T{k}", "trapmf",
                               (centre - half, centre - flat, centre + flat, centre + half)))
    return result


@st.composite
def variables(draw, name):
    low = draw(st.sampled_from([-3.0, -1.0, 0.0, -100.0]))
    span = draw(st.sampled_from([1.0, 6.0, 10.0, 250.0]))
    count = draw(st.integers(2, 6))
    return Variable(name, low, low + span, draw(terms(low, low + span, count)))


@st.composite
def systems(draw):
    inputs = [draw(variables("x")), draw(variables("y"))]
    outputs = [draw(variables(f"z{j}")) for j in range(draw(st.integers(1, 2)))]
    rules = []
    for a in range(1, len(inputs[0].terms) + 1):
        for b in range(0, len(inputs[1].terms) + 1):
            if draw(st.integers(0, 3)) == 0:
                continue
            sign_b = -1 if b and draw(st.integers(0, 5)) == 0 else 1
            consequent = [draw(st.integers(0, len(v.terms))) for v in outputs]
            if not any(consequent):
                consequent[0] = 1
            weight = draw(st.sampled_from([1.0, 1.0, 0.5, 0.25]))
            connective = "or" if draw(st.integers(0, 6)) == 0 else "and"
            rules.append(Rule([a, sign_b * b], consequent, weight, connective))
    if not rules:
        rules.append(Rule([1, 0], [1] * len(outputs)))
    return FuzzySystem("random", inputs, outputs, rules)


def inputs_for(system):
    return st.tuples(*[st.floats(v.low, v.high) for v in system.inputs])
