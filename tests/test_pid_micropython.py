"""PIDFixed under the real micropython binary: the golden vectors replay
bit-identically, and update() + set_tunings() allocate nothing after warm-up.
Without the binary these skip on a laptop and fail under CI=true (conftest)."""
from conftest import run_micropython

REPLAY_SCRIPT = r"""
import json, sys
sys.path.append("tests")
from pid_vector_replay import replay

with open("tests/vectors/pid_fixed.json") as f:
    vectors = json.load(f)
steps = 0
for case in vectors["cases"]:
    problem = replay(case)
    if problem:
        print("MISMATCH", case["name"], problem)
    steps += len(case["steps"])
print("REPLAYED", len(vectors["cases"]), steps)
"""

ALLOCATION_SCRIPT = r"""
import gc
from shared.pid import PIDFixed

def allocated_bytes(step, calls):
    for i in range(50):          # warm-up
        step(i)
    gc.collect()
    gc.disable()
    before = gc.mem_alloc()
    for i in range(calls):
        step(i)
    after = gc.mem_alloc()
    gc.enable()
    return after - before

pid = PIDFixed.from_float(8.0, 0.1, 0.01, 0.01, -255, 255, 0.05)
big = PIDFixed((1 << 29) - 1, (1 << 29) - 1, (1 << 29) - 1, -(1 << 16), 1 << 16, 1234)

def control_step(i):
    # what the fuzzy-PID does every step: new gains, then one update
    pid.set_tunings(300000 + 97 * (i & 1023), 66 + (i & 255), 65536 - (i & 4095))
    pid.update(2000 + (i & 63), (i * 37) & 4095)

def extreme_step(i):
    big.set_tunings((1 << 29) - 1 - i, -(i << 10), 1 + i, (i & 1) == 1)
    big.update((i * 1000003) & 0xFFFFFFF, -((i * 7919) & 0xFFFFFFF))
    if i % 100 == 0:
        big.set_manual(i)
        big.update(0, i)
        big.set_auto(i, -i)

def allocating_step(i):
    return (i, i + 1)            # a tuple: the measurement must see it

print("CONTROL", allocated_bytes(control_step, 1000))
print("EXTREME", allocated_bytes(extreme_step, 1000))
print("TUPLE", allocated_bytes(allocating_step, 1000))
print("OUTPUT", pid.output, big.output)
"""


def output_lines(result):
    assert result.returncode == 0, result.stdout + result.stderr
    return dict(line.split(" ", 1) for line in result.stdout.splitlines() if " " in line)


def test_micropython_replays_the_golden_vectors_bit_identically(micropython):
    result = run_micropython(micropython, REPLAY_SCRIPT)
    assert "MISMATCH" not in result.stdout, result.stdout
    lines = output_lines(result)
    cases, steps = lines["REPLAYED"].split()
    assert int(cases) >= 8 and int(steps) > 1500


def test_micropython_pid_step_allocates_nothing_after_warm_up(micropython):
    lines = output_lines(run_micropython(micropython, ALLOCATION_SCRIPT))
    assert int(lines["CONTROL"]) == 0
    assert int(lines["EXTREME"]) == 0
    # The measurement itself can see an allocation (so the zeros above mean something).
    assert int(lines["TUPLE"]) > 0


FLOAT_SCRIPT = r"""
from shared.pid import PID
pid = PID.from_per_sample_gains(8.0, 0.001, 1.0, 0.01, -255.0, 255.0, 0.02, False)
outputs = []
measurement = 0.0
for k in range(300):
    if k == 100:
        pid.set_tunings(4.0, 0.5, 0.02, True)
    if k == 150:
        pid.set_manual(40.0)
    if k == 170:
        pid.set_auto(700.0, measurement)
    outputs.append(pid.update(700.0 if k < 200 else -300.0, measurement))
    measurement += outputs[-1] * 0.05
print("FLOAT " + " ".join(repr(o) for o in outputs))
"""


def test_micropython_float_pid_matches_cpython(micropython):
    result = run_micropython(micropython, FLOAT_SCRIPT)
    line = output_lines(result)["FLOAT"]
    theirs = [float(value) for value in line.split()]
    namespace = {}
    exec(FLOAT_SCRIPT.replace('print("FLOAT "', 'result = ("FLOAT "'), namespace)
    ours = namespace["outputs"]
    assert len(theirs) == len(ours) == 300
    assert all(abs(a - b) <= 1e-9 * (1 + abs(b)) for a, b in zip(theirs, ours))
    assert max(ours) == 255.0 and min(ours) < 0     # it saturates and reverses
