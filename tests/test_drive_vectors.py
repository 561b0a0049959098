"""The brain's golden tick traces (tests/vectors/drive_ticks.json): current,
replayed bit-identically on CPython and under the real micropython binary,
and within the handbook's +-2**30 on every int while they run."""
import json
import subprocess
import sys

from conftest import REPO_ROOT, VECTORS_DIR, run_micropython
from drive_vector_replay import replay
from int_range import IntsWithin2Pow30


def scenarios():
    return json.loads((VECTORS_DIR / "drive_ticks.json").read_text())["scenarios"]


def test_vectors_are_current():
    result = subprocess.run([sys.executable, "tools/gen_drive_vectors.py", "--check"],
                            cwd=str(REPO_ROOT), capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr


def test_vectors_cover_every_state_and_both_structures():
    states = set()
    structures = set()
    for s in scenarios():
        structures.add(s["settings"].get("loop_structure", 1))
        states.update(row[3] for row in s["ticks"])
    assert states == {0, 1, 2, 3, 4, 5} and structures == {0, 1}


def test_cpython_replays_every_tick():
    for scenario in scenarios():
        assert replay(scenario) is None, scenario["name"]


TRACED_TICKS = 60  # per scenario: tracing every line is slow, and motion starts early


def test_every_int_stays_within_2_pow_30_while_the_brain_runs():
    with IntsWithin2Pow30(("shared/drive/brain.py", "shared/drive/profile.py",
                           "shared/drive/motor_output.py", "shared/drive/odometry.py",
                           "shared/drive/controllers.py", "shared/pid.py",
                           "shared/fuzzy_pid.py", "shared/fuzzy/engine_fixed.py",
                           "shared/fixed.py")):
        for scenario in scenarios():
            for start in (0, len(scenario["ticks"]) // 2):
                # the start of each scenario, and its middle (from a fresh
                # brain: a mismatch there is expected, the range check is not)
                part = dict(scenario)
                part["ticks"] = scenario["ticks"][start:start + TRACED_TICKS]
                part["events"] = [e for e in scenario["events"] if e[0] < TRACED_TICKS] \
                    if start == 0 else [[0] + e[1:] for e in scenario["events"][:1]]
                result = replay(part)
                assert start or result is None, scenario["name"]


REPLAY = r"""
import json, sys
sys.path.append("tests")
from drive_vector_replay import replay
with open("tests/vectors/drive_ticks.json") as f:
    data = json.load(f)
ticks = 0
for s in data["scenarios"]:
    problem = replay(s)
    if problem:
        print("MISMATCH", s["name"], problem)
    ticks += len(s["ticks"])
print("REPLAYED", len(data["scenarios"]), ticks)
"""


def test_micropython_replays_every_tick_bit_identically(micropython):
    result = run_micropython(micropython, REPLAY, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    total = sum(len(s["ticks"]) for s in scenarios())
    assert "MISMATCH" not in result.stdout, result.stdout
    assert "REPLAYED %d %d" % (len(scenarios()), total) in result.stdout, result.stdout
