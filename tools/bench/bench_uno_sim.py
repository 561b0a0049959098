#!/usr/bin/env python3
"""Speed of the uno_sim harness (tools/uno_sim, host/sim/avr/uno_sim.py):
simulated seconds per wall second of an ATmega328P at 16 MHz, stepped as the
co-simulation steps it (1 ms runs, the marker edges read after each), for
  - ticker.elf: a sleeping firmware woken by a 1 kHz timer (the sketch's shape),
  - loop.elf: a busy loop that never sleeps (the worst case),
  - the sketch (firmware_arduino/build/alex.elf), if it is built;
and the cost of one run() call (a 1-cycle step). Median of --rounds rounds.

    python tools/bench/bench_uno_sim.py [--seconds S] [--rounds N] [--json FILE]
Needs simavr, libsimavr-dev, gcc-avr and avr-libc.
"""
import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from host.sim.avr.uno_sim import CYCLES_PER_MS, HARNESS_DIR, UnoSim  # noqa: E402

SKETCH = REPO_ROOT / "firmware_arduino" / "build" / "alex.elf"


def lockstep_speed(elf, seconds, markers=("PC0", "PC1")):
    """Simulated s per wall s, in 1 ms runs with the marker edges read each time."""
    with UnoSim(elf) as sim:
        for pin in markers:
            sim.add_marker(pin)
        steps = int(seconds * 1000)
        began = time.perf_counter()
        for _ in range(steps):
            sim.run(CYCLES_PER_MS)
            sim.marker_edges()
        took = time.perf_counter() - began
    return seconds / took


def call_cost_us(elf, calls=200_000):
    with UnoSim(elf) as sim:
        began = time.perf_counter()
        for _ in range(calls):
            sim.run(1)
        return (time.perf_counter() - began) / calls * 1e6


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds a round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    built = subprocess.run(["make", "-C", str(HARNESS_DIR), "all", "test-programs"],
                           capture_output=True, text=True, timeout=300)
    if built.returncode != 0:
        sys.exit("make -C tools/uno_sim failed:\n" + built.stderr)
    programs = {"ticker.elf (sleeps, 1 kHz timer)": HARNESS_DIR / "build" / "test" / "ticker.elf",
                "loop.elf (busy, never sleeps)": HARNESS_DIR / "build" / "test" / "loop.elf"}
    if SKETCH.exists():
        programs["firmware_arduino/build/alex.elf (the sketch)"] = SKETCH
    results = {}
    for name, elf in programs.items():
        rounds = [lockstep_speed(elf, args.seconds) for _ in range(args.rounds)]
        results[name] = {"speed_x": statistics.median(rounds), "rounds": rounds}
    cost = statistics.median(call_cost_us(programs["loop.elf (busy, never sleeps)"])
                             for _ in range(args.rounds))
    print("| firmware, run in 1 ms steps | simulated s per wall s (median of %d) |"
          % args.rounds)
    print("|---|---|")
    for name, r in results.items():
        print("| %s | %.1f× |" % (name, r["speed_x"]))
    print("\none run() call of 1 cycle from Python: %.2f µs" % cost)
    if args.json:
        Path(args.json).write_text(json.dumps({"lockstep_1ms": results, "call_cost_us": cost},
                                              indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
