#!/usr/bin/env python3
"""The twin's speed: real-time factor and the compare matrix's wall time.

    python tools/bench/bench_twin.py [--quick] [--matrix N] [--jobs J] [--json FILE]

Fixed set: the maze course of seed 3, MOVE its length (4922 mm) at 200 mm/s
with ALEX's default settings, timed
  * pid          DEFAULT_GAINS (fuzzy off), through Twin.run_ms (the full
                 brain slot: UART pacing and Robot.tick every millisecond);
  * fuzzy_pid    the same gains with the fuzzy flag on: the brain's fuzzy-PID
                 (the Uno's closed-form path) at every control tick;
  * the same two through run_lockstep, as `alex compare` runs them
                 (host/apps/compare.py: no idle UART work).
The real-time factor is simulated seconds per CPU second of this process
(one core; the wall-clock figure is printed too, and suffers when other work
shares the cores), best of --rounds. With --matrix N it also times `alex compare --courses N --jobs J`
in-process (wall time and CPU seconds of all processes).
"""
import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from host.apps import compare, tune  # noqa: E402
from host.sim.courses import make_course  # noqa: E402
from shared.drive import config  # noqa: E402
from shared.protocol.messages import STATE_MOVING  # noqa: E402

COURSE, SEED, SPEED = "maze", 3, 200


def _gains(fuzzy):
    g = config.DEFAULT_GAINS.copy()
    g.fuzzy = 1 if fuzzy else 0
    return g


def one_run(fuzzy, fast):
    course = make_course(COURSE, SEED)
    twin = tune.make_twin(course, SEED, config.DriveSettings(), _gains(fuzzy))
    brain = twin.brain.robot.brain
    twin.run_ms(20)
    brain.start_move(int(round(course.length_mm)), SPEED)
    t0 = time.perf_counter()
    c0 = time.process_time()
    if fast:
        compare.run_lockstep(twin, lambda tw: None, lambda: brain.state != STATE_MOVING, 60000)
    else:
        twin.run_until(lambda tw: brain.state != STATE_MOVING, 60000)
    cpu = time.process_time() - c0
    wall = time.perf_counter() - t0
    return (twin.now_ms - 20) / 1000.0, cpu, wall


def rtf(fuzzy, fast, rounds):
    best = None
    for _ in range(rounds):
        sim_s, cpu, wall = one_run(fuzzy, fast)
        if best is None or cpu < best[1]:
            best = (sim_s, cpu, wall)
    return {"sim_s": best[0], "cpu_s": best[1], "wall_s": best[2],
            "real_time_factor": best[0] / best[1],
            "real_time_factor_wall": best[0] / best[2]}


def update_cost_us(count=3000):
    """One fuzzy-PID update on CPython, the Uno's path against the general
    FixedEngine path, on the same input stream (best of 3 passes)."""
    from shared.fuzzy_pid import seed_fuzzy_pid_fixed
    from shared.fuzzy_pid_uno import seed_fuzzy_pid_uno
    out = {}
    for name, make in (("uno_closed_form", seed_fuzzy_pid_uno),
                       ("fixed_engine", seed_fuzzy_pid_fixed)):
        best = None
        for _ in range(3):
            controller = make()
            t0 = time.perf_counter()
            for i in range(count):
                controller.update(1000 + (i * 37) % 200, 1000 + (i * 53) % 230)
            us = (time.perf_counter() - t0) / count * 1e6
            best = us if best is None else min(best, us)
        out[name] = best
    out["ratio"] = out["fixed_engine"] / out["uno_closed_form"]
    return out


def matrix(n, jobs):
    t0 = time.perf_counter()
    c0 = os.times()
    compare.run_matrix(n, 0, jobs, progress=False)
    c1 = os.times()
    cpu = (c1.user - c0.user) + (c1.system - c0.system) + (c1.children_user - c0.children_user) \
        + (c1.children_system - c0.children_system)
    return {"courses": n, "jobs": jobs, "wall_s": time.perf_counter() - t0, "cpu_s": cpu,
            "runs": n * (len(compare.STRUCTURES) * len(compare.CONTROLLERS)
                         * len(compare.GAIN_SETS) + 1)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one round each")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--matrix", type=int, default=0, metavar="N",
                    help="also time the N-course compare matrix")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    rounds = 1 if args.quick else args.rounds
    out = {"course": COURSE, "seed": SEED, "speed_mm_s": SPEED, "load_average":
           os.getloadavg()[0] if hasattr(os, "getloadavg") else None}
    for name, fuzzy, fast in (("pid", False, False), ("fuzzy_pid", True, False),
                              ("fuzzy_pid_lockstep", True, True),
                              ("pid_lockstep", False, True)):
        r = rtf(fuzzy, fast, rounds)
        out[name] = r
        print(f"{name:26s} {r['sim_s']:6.2f} s simulated in {r['cpu_s']:6.3f} s CPU: "
              f"{r['real_time_factor']:6.1f}x real time ({r['real_time_factor_wall']:.1f}x "
              f"by the wall clock)")
    cost = update_cost_us()
    out["fuzzy_pid_update_us"] = cost
    print(f"fuzzy-PID update on CPython: Uno closed form {cost['uno_closed_form']:.1f} us, "
          f"FixedEngine {cost['fixed_engine']:.1f} us ({cost['ratio']:.1f}x)")
    if args.matrix:
        m = matrix(args.matrix, args.jobs)
        out["matrix"] = m
        print(f"matrix: {m['courses']} courses, {m['runs']} runs, --jobs {m['jobs']}: "
              f"{m['wall_s']:.1f} s wall, {m['cpu_s']:.1f} s CPU")
    print(f"load average at start: {out['load_average']}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
