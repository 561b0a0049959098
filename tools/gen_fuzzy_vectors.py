#!/usr/bin/env python3
"""Golden vectors for the fixed-point fuzzy engine, made by shared/.

tests/vectors/fuzzy_seed_fixed.json holds inputs (_u positions) and the
exact integers the seed system's fixed-point engine gives for them, with both
defuzzifiers. CPython, MicroPython and the C++ firmware replay the same file;
tests/test_fuzzy_vectors.py fails when this file is stale.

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
from shared.fuzzy_pid_rules import BUILTIN_NAME, build_seed_system  # noqa: E402

VECTORS = ROOT / "tests" / "vectors" / "fuzzy_seed_fixed.json"


def vector_inputs():
    rng = random.Random(20261212)
    grid = [i * SPAN_U // 6 for i in range(7)]
    cases = [[a, b] for a in grid for b in grid]                  # the 49 rule peaks
    cases += [[0, SPAN_U], [SPAN_U, 0], [1, SPAN_U - 1], [2047, 2049]]
    cases += [[rng.randint(0, SPAN_U), rng.randint(0, SPAN_U)] for _ in range(200)]
    return cases


def build():
    system = build_seed_system()
    engines = {"exact": FixedEngine(system, "exact"), "discrete": FixedEngine(system, "discrete")}
    cases = []
    for inputs_u in vector_inputs():
        case = {"in_u": inputs_u}
        for name, engine in engines.items():
            out = [0] * engine.n_outputs
            engine.evaluate_u(inputs_u, out)
            case[name] = out
        cases.append(case)
    return {
        "system": BUILTIN_NAME,
        "span_u": SPAN_U,
        "inputs": [v.name for v in system.inputs],
        "outputs": [v.name for v in system.outputs],
        "discrete_points": 101,
        "cases": cases,
    }


def render():
    return json.dumps(build(), indent=None, separators=(",", ":")) + "\n"


def main(argv):
    text = render()
    if "--check" in argv:
        if not VECTORS.exists() or VECTORS.read_text() != text:
            print(f"{VECTORS} is stale: run python tools/gen_fuzzy_vectors.py", file=sys.stderr)
            return 1
        return 0
    VECTORS.parent.mkdir(parents=True, exist_ok=True)
    VECTORS.write_text(text)
    print(f"wrote {VECTORS} ({len(build()['cases'])} cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
