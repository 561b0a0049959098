#!/usr/bin/env python3
"""Golden vectors for the fixed-point fuzzy engine, made by shared/.

tests/vectors/fuzzy_seed_fixed.json holds inputs (_u positions) and the
exact integers the seed system's fixed-point engine gives for them, with both
defuzzifiers. tests/vectors/fuzzy_pid_fixed.json holds closed sequences of
(setpoint, measurement) steps through the built-in seed-fuzzy-pid controller
(forward and steering) and the output and Q16 gains after each step.
CPython, MicroPython and the C++ firmware replay the same files;
tests/test_fuzzy_vectors.py fails when they are stale.

    python tools/gen_fuzzy_vectors.py          # rewrite the file
    python tools/gen_fuzzy_vectors.py --check  # exit 1 if it is stale
"""
import json
import random
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from shared.fixed import SPAN_U  # noqa: E402
from shared.fuzzy.engine_fixed import FixedEngine  # noqa: E402
from shared.fuzzy_pid import seed_fuzzy_pid_fixed  # noqa: E402
from shared.fuzzy_pid_rules import BUILTIN_NAME, build_seed_system  # noqa: E402

VECTORS = ROOT / "tests" / "vectors" / "fuzzy_seed_fixed.json"
PID_VECTORS = ROOT / "tests" / "vectors" / "fuzzy_pid_fixed.json"
MIXED_VECTORS = ROOT / "tests" / "vectors" / "fuzzy_mixed_fixed.json"

# A system that uses what the seed does not: trapmf shoulders, a plateau,
# NOT, OR, weights, "don't care", two outputs on other ranges. The file holds
# the .fis text itself, so every replayer builds the same system from it.
MIXED_FIS = """[System]
Name='mixed'
Type='mamdani'
NumInputs=2
NumOutputs=2
NumRules=6
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='distance'
Range=[0 100]
NumMFs=3
MF1='near':'trapmf',[0 0 20 45]
MF2='mid':'trimf',[25 50 75]
MF3='far':'trapmf',[55 80 100 100]

[Input2]
Name='slope'
Range=[-10 10]
NumMFs=3
MF1='down':'trapmf',[-10 -10 -6 0]
MF2='flat':'trimf',[-4 0 4]
MF3='up':'trapmf',[0 6 10 10]

[Output1]
Name='speed'
Range=[0 255]
NumMFs=3
MF1='slow':'trimf',[0 0 120]
MF2='cruise':'trapmf',[60 110 150 200]
MF3='fast':'trimf',[140 255 255]

[Output2]
Name='boost'
Range=[-1 1]
NumMFs=2
MF1='less':'trimf',[-1 -1 0.5]
MF2='more':'trimf',[-0.5 1 1]

[Rules]
1 0, 1 1 (1) : 1
2 2, 2 0 (1) : 1
3 -1, 3 2 (0.75) : 1
3 1, 2 1 (0.5) : 1
1 3, 0 2 (1) : 2
2 1, 1 1 (0.25) : 1
"""


def vector_inputs():
    rng = random.Random(20261212)
    grid = [i * SPAN_U // 6 for i in range(7)]
    cases = [[a, b] for a in grid for b in grid]                  # the 49 rule peaks
    cases += [[0, SPAN_U], [SPAN_U, 0], [1, SPAN_U - 1], [2047, 2049]]
    cases += [[rng.randint(0, SPAN_U), rng.randint(0, SPAN_U)] for _ in range(200)]
    return cases


def cases_for(engines, inputs):
    """One case per input: the input and every engine's integers for it."""
    cases = []
    for inputs_u in inputs:
        case = {"in_u": inputs_u}
        for name, engine in engines.items():
            out = [0] * engine.n_outputs
            engine.evaluate_u(inputs_u, out)
            case[name] = out
        cases.append(case)
    return cases


def build():
    system = build_seed_system()
    engines = {"exact": FixedEngine(system, "exact"), "discrete": FixedEngine(system, "discrete")}
    cases = cases_for(engines, vector_inputs())
    return {
        "system": BUILTIN_NAME,
        "span_u": SPAN_U,
        "inputs": [v.name for v in system.inputs],
        "outputs": [v.name for v in system.outputs],
        "discrete_points": 101,
        "cases": cases,
    }


def pid_sequences():
    runs = []
    for run, axis in enumerate(("forward", "forward", "forward", "steering", "steering")):
        rng = random.Random(1000 + run)
        controller = seed_fuzzy_pid_fixed(axis)
        measurement = 0
        setpoint = 0
        steps = []
        for k in range(150):
            if k % 40 == 0:
                setpoint = rng.choice([0, 60, 150, -90, 400])
            # A plant-like walk: the measurement follows the last output, with noise.
            out = controller.pid.output
            measurement += out // 16 + rng.randint(-3, 3)
            output = controller.update(setpoint, measurement)
            steps.append([setpoint, measurement, output] + list(controller.gains_q16))
        runs.append({"axis": axis, "steps": steps})
    return {"controller": BUILTIN_NAME, "step_fields": ["setpoint", "measurement", "output",
                                                         "kp_q16", "ki_q16", "kd_q16"],
            "runs": runs}


def mixed_vectors():
    from shared.fuzzy.fis import read_fis
    system = read_fis(MIXED_FIS, "mixed.fis")
    rng = random.Random(7)
    engines = {"exact": FixedEngine(system, "exact"), "discrete_51": FixedEngine(system, "discrete", 51)}
    inputs = [[0, 0], [SPAN_U, SPAN_U], [SPAN_U // 2, SPAN_U // 2]] + \
        [[rng.randint(0, SPAN_U), rng.randint(0, SPAN_U)] for _ in range(150)]
    cases = cases_for(engines, inputs)
    return {"fis": MIXED_FIS, "discrete_points": 51, "cases": cases}


def render_all():
    dump = lambda data: json.dumps(data, indent=None, separators=(",", ":")) + "\n"  # noqa: E731
    return {VECTORS: dump(build()), PID_VECTORS: dump(pid_sequences()),
            MIXED_VECTORS: dump(mixed_vectors())}


def main(argv):
    files = render_all()
    if "--check" in argv:
        stale = [p for p, text in files.items() if not p.exists() or p.read_text() != text]
        for path in stale:
            print(f"{path} is stale: run python tools/gen_fuzzy_vectors.py", file=sys.stderr)
        return 1 if stale else 0
    for path, text in files.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
