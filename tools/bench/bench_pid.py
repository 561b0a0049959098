#!/usr/bin/env python3
"""PID step costs on CPython and under the real micropython binary.

    python tools/bench/bench_pid.py [--quick]
"""
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from shared.pid import PID, PIDFixed  # noqa: E402

SCRIPT = """
import time
from shared.pid import PIDFixed
pid = PIDFixed.from_per_sample_gains(8.0, 0.001, 1.0, -255, 255)
def updates(n):
    t0 = time.ticks_us()
    for i in range(n):
        pid.update(100, (i * 37) % 241 - 20)
    return time.ticks_diff(time.ticks_us(), t0) / n
def gains(n):
    t0 = time.ticks_us()
    for i in range(n):
        pid.set_tunings(524288 + i, 66, 65536)
    return time.ticks_diff(time.ticks_us(), t0) / n
updates(100)
print(updates(20000), gains(20000))
"""


def per_call_us(fn, n, rounds):
    times = []
    for _ in range(rounds):
        start = time.perf_counter_ns()
        fn(n)
        times.append((time.perf_counter_ns() - start) / n / 1000)
    return statistics.median(times)


def main(argv):
    rounds = 3 if "--quick" in argv else 11
    fixed = PIDFixed.from_per_sample_gains(8.0, 0.001, 1.0, -255, 255)
    floating = PID.from_per_sample_gains(8.0, 0.001, 1.0, 0.01, -255, 255)

    def fixed_updates(n):
        for i in range(n):
            fixed.update(100, (i * 37) % 241 - 20)

    def fixed_gains(n):
        for i in range(n):
            fixed.set_tunings(524288 + i, 66, 65536)

    def float_updates(n):
        for i in range(n):
            floating.update(100.0, (i * 37) % 241 - 20.0)
    rows = [("float PID.update", per_call_us(float_updates, 20000, rounds)),
            ("PIDFixed.update", per_call_us(fixed_updates, 20000, rounds)),
            ("PIDFixed.set_tunings", per_call_us(fixed_gains, 20000, rounds))]
    binary = shutil.which("micropython") or str(Path(sys.executable).parent / "micropython")
    mp = ["—", "—", "—"]
    if Path(binary).exists():
        result = subprocess.run([binary, "-c", SCRIPT], cwd=ROOT, capture_output=True,
                                text=True, timeout=300, env=dict(os.environ, MICROPYPATH=str(ROOT)))
        if result.returncode == 0:
            update_us, gains_us = result.stdout.split()
            mp = ["—", f"{float(update_us):.2f}", f"{float(gains_us):.2f}"]
    print("| call | CPython µs | MicroPython µs |")
    print("|---|---:|---:|")
    for (name, us), mp_us in zip(rows, mp):
        print(f"| {name} | {us:.2f} | {mp_us} |")


if __name__ == "__main__":
    main(sys.argv[1:])
