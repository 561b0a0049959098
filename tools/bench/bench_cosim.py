#!/usr/bin/env python3
"""The co-simulation's speed and timing: the firmware ELF in simavr as the
twin's brain (host/sim/avr/firmware_brain.py).

    python tools/bench/bench_cosim.py [--elf firmware_arduino/build/alex.elf]
                                      [--rounds 3] [--pings 50] [--json FILE]

  * real time: simulated seconds per second of the whole co-simulation
    (AVR, lockstep, plant, UART, Session and console), on a fixed console
    script, the maze course of seed 3: goto LF, goto R, f 500, l 90 (waits
    between). Per CPU second of this process (one core) and per wall second,
    best of --rounds; the Python brain on the same script for scale; and the
    lockstep alone with the robot idle and in a MOVE (no host traffic).
  * cycles per control tick on the real ELF, from the sketch's TICK and
    CONTROL marker pins (hal/markers.h): min, median, max over a MOVE 500 mm
    with PID and one with fuzzy-PID, against issue 8's budget (the whole
    control tick within 5 % of the 10 ms period: 8,000 cycles).
  * command round trip over a pty at 115200 baud: `alex twin --firmware ELF
    --pty` (paced to the wall clock), a Session from this process, --pings
    PINGs timed; against the floor: the PING's and the ACK's bytes on the
    wire (10 bit times each) plus one control period (10 ms).
Build the ELF first: make -C firmware_arduino.
"""
import argparse
import contextlib
import io
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from host.link import Session  # noqa: E402
from host.sim.build import make_twin  # noqa: E402
from host.apps.script import run_script  # noqa: E402
from host.sim.sim_port import SimTimePort  # noqa: E402
from shared.drive.config import CONTROL_PERIOD_MS  # noqa: E402
from shared.protocol import frame as framing  # noqa: E402
from shared.protocol import messages as m  # noqa: E402

SCRIPT = "goto LF\nwait\ngoto R\nwait\nf 500\nwait\nl 90\nwait\n"
COURSE, SEED = "maze", 3
BAUD = 115200
BITS_PER_BYTE = 10
CYCLES_PER_CONTROL_PERIOD = 160_000
TICK_BUDGET_CYCLES = CYCLES_PER_CONTROL_PERIOD * 5 // 100


def script_run(firmware, path):
    args = argparse.Namespace(script=str(path), trace=None, course=COURSE, seed=SEED,
                              params=None, structure=None, hold=None, baud=BAUD,
                              firmware=firmware)
    sink = io.StringIO()
    t0, c0 = time.perf_counter(), time.process_time()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        run_script(args)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    sim_s = float(sink.getvalue().rsplit("twin: ", 1)[1].split(" s simulated")[0])
    return sim_s, cpu, wall


def best_of(rounds, run):
    best = None
    for _ in range(rounds):
        sim_s, cpu, wall = run()
        if best is None or cpu < best[1]:
            best = (sim_s, cpu, wall)
    sim_s, cpu, wall = best
    return {"sim_s": round(sim_s, 3), "cpu_s": round(cpu, 3), "wall_s": round(wall, 3),
            "real_time_factor": round(sim_s / cpu, 2),
            "real_time_factor_wall": round(sim_s / wall, 2)}


def lockstep_run(elf, moving):
    twin = make_twin("flat", 0, firmware=elf)
    try:
        if moving:
            port = SimTimePort(twin, grid_ms=CONTROL_PERIOD_MS)
            session = Session(port=port, heartbeat_s=0, boot_wait_s=0, timeout_s=1.0,
                              retries=1, auto_reconnect=False, session_id=1)
            session.open()
            session.move(2000, 300)
        t0, c0, start = time.perf_counter(), time.process_time(), twin.now_ms
        twin.run_ms(5000)
        return ((twin.now_ms - start) / 1000.0, time.process_time() - c0,
                time.perf_counter() - t0)
    finally:
        twin.brain.close()


def control_tick_cycles(elf, fuzzy):
    # counts late ticks instead of raising: the figure is what this reports
    twin = make_twin("flat", 0, firmware=elf, late="count")
    try:
        port = SimTimePort(twin, grid_ms=CONTROL_PERIOD_MS)
        session = Session(port=port, heartbeat_s=0, boot_wait_s=0, timeout_s=1.0, retries=1,
                          auto_reconnect=False, session_id=1)
        session.open()
        if fuzzy:
            session.set_gains(fuzzy=True)
        del twin.brain.control_tick_cycles[:]
        session.move(500, 200)
        twin.run_ms(4000)
        ticks = sorted(twin.brain.control_tick_cycles)
        return {"n": len(ticks), "min": ticks[0], "median": ticks[len(ticks) // 2],
                "max": ticks[-1], "budget": TICK_BUDGET_CYCLES,
                "late_ticks": twin.brain.late_ticks}
    finally:
        twin.brain.close()


def pty_round_trip(elf, pings):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    args = [sys.executable, "-m", "host", "twin", "--pty"]
    if elf:
        args += ["--firmware", str(elf)]
    peer = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=str(ROOT), env=env)
    try:
        path = peer.stdout.readline().strip()
        times_ms = []
        with Session(path, heartbeat_s=0, timeout_s=1.0) as session:
            for _ in range(5):
                session.ping()                 # warm-up
            for _ in range(pings):
                t0 = time.perf_counter()
                session.ping()
                times_ms.append((time.perf_counter() - t0) * 1000.0)
                time.sleep(0.013)              # off the control period's phase
    finally:
        peer.terminate()
        peer.wait(timeout=10)
    command = 1 + len(framing.encode_frame(m.COMMAND, 1, m.BY_NAME["PING"].msg_id))
    reply = len(framing.encode_frame(m.REPLY, 1, m.BY_NAME["ACK"].msg_id,
                                     m.BY_NAME["ACK"].pack((m.BY_NAME["PING"].msg_id,))))
    wire_ms = (command + reply) * BITS_PER_BYTE * 1000.0 / BAUD
    times_ms.sort()
    return {"pings": pings, "min_ms": round(times_ms[0], 2),
            "median_ms": round(statistics.median(times_ms), 2),
            "p95_ms": round(times_ms[int(0.95 * (len(times_ms) - 1))], 2),
            "max_ms": round(times_ms[-1], 2), "wire_bytes": command + reply,
            "wire_ms": round(wire_ms, 2), "floor_ms": round(wire_ms + CONTROL_PERIOD_MS, 2)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elf", default=str(ROOT / "firmware_arduino" / "build" / "alex.elf"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--pings", type=int, default=50)
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    elf = args.elf
    sketch = ROOT / "firmware_arduino"
    if not os.path.exists(elf) and Path(elf) == sketch / "build" / "alex.elf":
        if not (sketch / "Makefile").exists():
            print("bench_cosim: skipped, the sketch (firmware_arduino/Makefile) is not in this "
                  "tree")
            return 0
        built = subprocess.run(["make", "-C", str(sketch)], capture_output=True, text=True,
                               timeout=600)
        if built.returncode != 0:
            print("bench_cosim: `make -C firmware_arduino` failed: %s"
                  % (built.stderr or built.stdout).strip()[-300:], file=sys.stderr)
            return 2
    out = {"elf": elf, "load_average": os.getloadavg()[0] if hasattr(os, "getloadavg") else None}
    script = Path(os.environ.get("TMPDIR", "/tmp")) / ("bench_cosim_%d.txt" % os.getpid())
    script.write_text(SCRIPT)
    try:
        for name, firmware in (("script_firmware", elf), ("script_python", None)):
            r = best_of(args.rounds, lambda: script_run(firmware, script))
            out[name] = r
            print("%-22s %6.2f s simulated in %6.2f s CPU: %5.1fx real time (%.1fx by the "
                  "wall clock)" % (name, r["sim_s"], r["cpu_s"], r["real_time_factor"],
                                   r["real_time_factor_wall"]))
    finally:
        script.unlink()
    for name, moving in (("lockstep_idle", False), ("lockstep_moving", True)):
        r = best_of(args.rounds, lambda: lockstep_run(elf, moving))
        out[name] = r
        print("%-22s %6.2f s simulated in %6.2f s CPU: %5.1fx real time (%.1fx by the wall "
              "clock)" % (name, r["sim_s"], r["cpu_s"], r["real_time_factor"],
                          r["real_time_factor_wall"]))
    for name, fuzzy in (("control_tick_pid", False), ("control_tick_fuzzy_pid", True)):
        r = control_tick_cycles(elf, fuzzy)
        out[name] = r
        print("%-22s cycles per control tick over %d ticks: min %d, median %d, max %d "
              "(budget %d); late ticks %d" % (name, r["n"], r["min"], r["median"], r["max"],
                                             r["budget"], r["late_ticks"]))
    for name, firmware in (("pty_firmware", elf), ("pty_python", None)):
        r = pty_round_trip(firmware, args.pings)
        out[name] = r
        print("%-22s PING round trip over %d: min %.2f, median %.2f, p95 %.2f, max %.2f ms; "
              "floor %.2f ms (%d bytes on the wire, %.2f ms, + one control period)" % (
                  name, r["pings"], r["min_ms"], r["median_ms"], r["p95_ms"], r["max_ms"],
                  r["floor_ms"], r["wire_bytes"], r["wire_ms"]))
    print("load average at start: %s" % out["load_average"])
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
