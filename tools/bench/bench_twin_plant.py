#!/usr/bin/env python3
"""Plant.step cost (host/sim/plant.py) in a few driving situations, timed in
interleaved rounds beside an anchor, a float PID update (shared/pid.py), so
the ratio stays readable on a shared, noisy machine.

    python tools/bench/bench_twin_plant.py [--quick]
"""
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from host.sim.courses import make_course  # noqa: E402
from host.sim.params import load_params, with_overrides  # noqa: E402
from host.sim.plant import Plant  # noqa: E402
from shared.pid import PID  # noqa: E402

STEPS = 20000


def plant_case(params, course, pwm_of_step):
    """A function running STEPS steps, reading both encoders each step as a
    brain does; the PWM pattern is precomputed so only the plant is timed."""
    plant = Plant(params, course, seed=1)
    pwms = [pwm_of_step(i) for i in range(STEPS)]

    def run():
        step = plant.step
        for left, right in pwms:
            step(left, right)
            plant.left_ticks, plant.right_ticks
    return run


def pid_anchor():
    pid = PID.from_per_sample_gains(8.0, 0.001, 1.0, 0.01, -255, 255)
    errors = [(i * 37) % 241 - 20 for i in range(STEPS)]

    def run():
        for e in errors:
            pid.update(100, e)
    return run


def main(argv):
    rounds = 3 if "--quick" in argv else 11
    params = load_params()
    cases = {
        "driving, flat (200/190)": plant_case(params, make_course("flat"), lambda i: (200, 190)),
        "driving, maze seed 1": plant_case(params, make_course("maze", 1), lambda i: (200, 190)),
        "at rest, pwm 0 (stick check)": plant_case(params, make_course("flat"), lambda i: (0, 0)),
        "around breakaway (pwm 45-51)": plant_case(
            params, make_course("flat"), lambda i: (45 + (i // 7) % 7, 45 + (i // 5) % 7)),
        "maze, encoder noise 0.3 tick": plant_case(
            with_overrides(params, {"encoder": {"noise_ticks_std": 0.3}}),
            make_course("maze", 1), lambda i: (200, 190)),
        "anchor: float PID update": pid_anchor(),
    }
    times = {name: [] for name in cases}
    for _ in range(rounds):
        for name, run in cases.items():
            start = time.perf_counter_ns()
            run()
            times[name].append((time.perf_counter_ns() - start) / STEPS / 1000)
    anchor = statistics.median(times["anchor: float PID update"])
    print(f"CPython {sys.version.split()[0]}, {rounds} interleaved rounds of {STEPS} steps, "
          "median per step\n")
    print("| case | µs / step | × float PID update |")
    print("|---|---:|---:|")
    for name, samples in times.items():
        us = statistics.median(samples)
        print(f"| {name} | {us:.2f} | {us / anchor:.2f}× |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
