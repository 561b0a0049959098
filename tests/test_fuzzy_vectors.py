"""Golden vectors of the fixed-point fuzzy engine: fresh, and bit-identical on
CPython and under the real micropython binary, which also allocates nothing."""
import json
import subprocess
import sys

from conftest import REPO_ROOT, VECTORS_DIR, run_micropython
from fuzzy_vector_replay import replay
from shared.fuzzy.engine_fixed import FixedEngine
from shared.fuzzy_pid_rules import build_seed_system

VECTORS = VECTORS_DIR / "fuzzy_seed_fixed.json"


def test_vectors_are_not_stale():
    result = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "gen_fuzzy_vectors.py"),
                             "--check"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def seed_engines():
    system = build_seed_system()
    return {"exact": FixedEngine(system, "exact"), "discrete": FixedEngine(system, "discrete")}


def test_cpython_replays_the_vectors():
    data = json.loads(VECTORS.read_text())
    assert len(data["cases"]) >= 250
    assert replay(seed_engines(), data["cases"]) == (2 * len(data["cases"]), 0)


REPLAY = """
import json, sys
sys.path.append('tests')
from fuzzy_vector_replay import allocated, replay
from shared.fuzzy.engine_fixed import FixedEngine
from shared.fuzzy_pid_rules import build_seed_system
with open('tests/vectors/fuzzy_seed_fixed.json') as f:
    data = json.load(f)
system = build_seed_system()
engines = {'exact': FixedEngine(system, 'exact'), 'discrete': FixedEngine(system, 'discrete')}
checked, mismatches = replay(engines, data['cases'])
for name in engines:
    print('ALLOC', name, allocated(engines[name], data['cases']))
print('CHECKED', checked, 'MISMATCHES', mismatches)
"""


def test_micropython_replays_the_vectors_bit_identically_without_allocating(micropython):
    result = run_micropython(micropython, REPLAY)
    assert result.returncode == 0, result.stdout + result.stderr
    n_cases = len(json.loads(VECTORS.read_text())["cases"])
    assert f"CHECKED {2 * n_cases} MISMATCHES 0" in result.stdout, result.stdout
    assert "ALLOC exact 0" in result.stdout, result.stdout
    assert "ALLOC discrete 0" in result.stdout, result.stdout


FLOAT_PATH = """
from shared.fuzzy_pid_rules import build_seed_system
from shared.fuzzy.fis import read_fis, write_fis
system = read_fis(write_fis(build_seed_system()))
for i in range(50):
    e = -3 + 6 * ((i * 37) % 50) / 49
    ec = -3 + 6 * ((i * 11) % 50) / 49
    print(repr(system.evaluate([e, ec], 'exact') + system.evaluate([e, ec], 'discrete')))
"""


def test_micropython_runs_the_float_engine_and_fis_parser_like_cpython(micropython):
    result = run_micropython(micropython, FLOAT_PATH)
    assert result.returncode == 0, result.stdout + result.stderr
    rows = [eval(line) for line in result.stdout.splitlines()]
    assert len(rows) == 50
    system = build_seed_system()
    for i, row in enumerate(rows):
        e = -3 + 6 * ((i * 37) % 50) / 49
        ec = -3 + 6 * ((i * 11) % 50) / 49
        expected = system.evaluate([e, ec], "exact") + system.evaluate([e, ec], "discrete")
        assert all(abs(a - b) <= 1e-12 for a, b in zip(row, expected)), (e, ec, row, expected)


MIXED = VECTORS_DIR / "fuzzy_mixed_fixed.json"


def mixed_engines(data):
    from shared.fuzzy.fis import read_fis
    system = read_fis(data["fis"], "mixed.fis")
    return {"exact": FixedEngine(system, "exact"),
            "discrete_51": FixedEngine(system, "discrete", data["discrete_points"])}


def test_cpython_replays_the_mixed_system_vectors():
    data = json.loads(MIXED.read_text())
    assert replay(mixed_engines(data), data["cases"]) == (2 * len(data["cases"]), 0)


MIXED_REPLAY = """
import json, sys
sys.path.append('tests')
from fuzzy_vector_replay import replay
from shared.fuzzy.engine_fixed import FixedEngine
from shared.fuzzy.fis import read_fis
with open('tests/vectors/fuzzy_mixed_fixed.json') as f:
    data = json.load(f)
system = read_fis(data['fis'], 'mixed.fis')
engines = {'exact': FixedEngine(system, 'exact'),
           'discrete_51': FixedEngine(system, 'discrete', data['discrete_points'])}
checked, mismatches = replay(engines, data['cases'])
print('CHECKED', checked, 'MISMATCHES', mismatches)
"""


def test_micropython_replays_the_mixed_system_bit_identically(micropython):
    result = run_micropython(micropython, MIXED_REPLAY)
    assert result.returncode == 0, result.stdout + result.stderr
    n_cases = len(json.loads(MIXED.read_text())["cases"])
    assert f"CHECKED {2 * n_cases} MISMATCHES 0" in result.stdout, result.stdout
