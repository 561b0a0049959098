"""`alex firmware cycles [--elf PATH] [--json FILE]`: cycles of the firmware's
core on an ATmega328P at 16 MHz, from marker pins stamped by the uno_sim
harness (host/sim/avr/uno_sim.py).

Without --elf it builds the benchmark (tools/uno_sim/bench/: make -C
tools/uno_sim bench) and runs each of its ELFs to the end. Each call is timed
between two writes of its marker pin, minus the markers' own cost (an empty
pair of writes, measured in the same ELF):
  fuzzy_pid_update  3 outputs + the PID step: every golden update in auto mode
                    with the fuzzy layer on (tests/vectors/fuzzy_pid_uno.json)
  pid_step          the PID step alone: every golden update with it off (the
                    same controller as the brain runs it, fuzzy off)
  control_tick      both wheels plus the brain: the Robot::tick calls that ran
                    the brain, over the golden drive scenarios
                    (tests/vectors/drive_ticks.json) streamed in over UART0,
                    tick() called every ms as the sketch does, a motion
                    running, telemetry at 50 Hz
  frame_decode      FrameDecoder::feed_byte, per byte of the golden frames and streams
and the outputs are checked against the golden integers (hashes; for the
decoder and the Robot, those of shared/'s reference code on the same inputs),
so the cycles are those of code that gives the right answers. With --elf it runs that
ELF for 1 s of AVR time and reports what the sketch's markers show
(firmware_arduino/alex/src/hal/markers.h): TICK (PC0, Arduino A0) is high
during each robot.tick() call, and CONTROL (PC1, A1) rises before TICK falls
when that call ran the brain; those calls are the control ticks (their cycles
include the two marker writes inside the pulse). It also gives the control
ticks' period and the stack's headroom. Exit 0, or 1 when an output differs from the golden one or a
budget is missed.

The control tick's figure comes from the shipped sketch: --scripts N (at
least 200 by default) seeded random command scripts (host/firmware/tick_scripts.py)
run on it, each control tick timed by the sketch's TICK and CONTROL markers
from its pass's start to the end of motors_write(); the worst script's seed
is printed, and --seed N replays that one script.
"""
import json
import os
import shutil
import statistics
import subprocess
import sys
from pathlib import Path

from shared.errors import AlexError
from host.sim.avr.uno_sim import (CYCLES_PER_MS, HARNESS_DIR, UnoSim, marker_intervals,
                                   marker_pulses, marker_rises)

BENCH_DIR = HARNESS_DIR / "bench"
BENCH_BUILD = HARNESS_DIR / "build" / "bench"
NAMES = ("fuzzy_pid_update", "pid_step", "control_tick", "frame_decode")
# The benchmark's marker pins (tools/uno_sim/bench/bench.cpp) and its ELFs.
BENCH_MARKERS = {"fuzzy_pid_update": "PB0", "pid_step": "PB1", "control_tick": "PB2",
                 "frame_decode": "PB3"}
EMPTY_MARKER = "PB4"
# control_tick's PB2 is high for every tick() call; PB5 rises inside it when
# the call ran the brain (the sketch's TICK and CONTROL, hal/markers.h).
BENCH_CONTROL_MARKER = "PB5"
BENCH_GROUPS = {"fuzzy": ("fuzzy_pid_update", "pid_step"), "frame": ("frame_decode",),
                "tick": ("control_tick",)}
# The sketch's markers (firmware_arduino/alex/src/hal/pins.h, markers.h).
SKETCH_TICK_MARKER = "PC0"
SKETCH_CONTROL_MARKER = "PC1"
SKETCH_RUN_MS = 1000
SKETCH_HELLO_MS = 100
SKETCH_MOVE_MS = 200
CONTROL_PERIOD_CYCLES = 160_000          # 10 ms at 16 MHz
# The budgets, in cycles.
BUDGETS = {
    "fuzzy_pid_update": {"median": 2500, "max": 3000},
    "pid_step": {"median": 500},
    "control_tick": {"max": CONTROL_PERIOD_CYCLES * 5 // 100},
}
CHUNK_CYCLES = 1_000_000
BENCH_LIMIT_CYCLES = 400_000_000         # 25 s of AVR time: far beyond any section
BUILD_TIMEOUT_S = 600


class BenchError(AlexError):
    """The cycles benchmark cannot be built or did not run to its end."""


def stats(values):
    values = sorted(values)
    return {"n": len(values), "min": values[0], "median": statistics.median(values),
            "max": values[-1]}


def build_bench(opt=None):
    """Builds the benchmark ELFs (make -C tools/uno_sim bench); their paths by group."""
    make = shutil.which("make")
    compiler = shutil.which("avr-g++")
    if not make or not compiler:
        raise BenchError("%s not found: apt-get install make gcc-avr avr-libc"
                         % ("make" if not make else "avr-g++"))
    command = [make, "-C", str(HARNESS_DIR), "bench", "PYTHON=" + sys.executable]
    if opt:
        command.append("BENCH_OPT=" + opt)
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=BUILD_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise BenchError("building the benchmark took over %d s" % BUILD_TIMEOUT_S) from None
    if done.returncode != 0:
        tail = " | ".join((done.stderr or done.stdout).strip().splitlines()[-4:])
        raise BenchError("`make -C tools/uno_sim bench` failed: %s" % tail)
    return {group: BENCH_BUILD / (group + ".elf") for group in BENCH_GROUPS}


def run_to_end(sim, limit_cycles=BENCH_LIMIT_CYCLES):
    """Runs until the AVR sleeps with interrupts off (the benchmark's end); the
    marker edges on the way."""
    edges = []
    while sim.cycle < limit_cycles:
        reason = sim.run(CHUNK_CYCLES)
        edges.extend(sim.marker_edges())
        if reason == "sleeping":
            return edges
        if reason == "crashed":
            raise BenchError("%s crashed in simavr at cycle %d (PC 0x%04x): %s"
                             % (sim.elf, sim.cycle, sim.pc, sim.log.strip()[-300:]))
    raise BenchError("%s did not finish within %d cycles" % (sim.elf, limit_cycles))


def _bench_data():
    sys.path.insert(0, str(BENCH_DIR))
    try:
        import bench_data
    finally:
        sys.path.remove(str(BENCH_DIR))
    return bench_data


def _frame_expected():
    """The hash and per-result counts of shared/protocol's decoder over the
    benchmark's byte stream (bench.cpp hashes the same fields)."""
    bench_data = _bench_data()
    from shared.protocol import frame as fr
    decoder = fr.FrameDecoder()
    h = 0
    for f in decoder.feed(bench_data.frame_stream()):
        for v in (f.kind, f.seq, f.msg_id, f.version, len(f.payload)) + tuple(f.payload):
            h = bench_data.mix(h, v)
    return h, list(decoder.counts), bench_data


def expected_results():
    frame_hash, frame_counts, bench_data = _frame_expected()
    fuzzy = json.loads(bench_data.FUZZY_VECTORS.read_text())
    return {"fuzzy": {"bench_fuzzy_hash": bench_data.fuzzy_expected(fuzzy)},
            "frame": {"bench_frame_hash": frame_hash, "bench_frame_counts": frame_counts},
            "tick": {"bench_tick_hash": bench_data.tick_expected(bench_data.tick_script())}}


def _uart_input(group):
    """What the group's ELF reads from UART0: the tick script (it does not fit
    the flash beside the Robot)."""
    if group != "tick":
        return b""
    bench_data = _bench_data()
    return bench_data.tick_stream(bench_data.tick_script())


def _read_results(sim, wanted):
    got = {}
    for name, value in wanted.items():
        address = sim.symbol(name)
        if isinstance(value, list):
            got[name] = [sim.read_int(address + 4 * i, 4) for i in range(len(value))]
        else:
            got[name] = sim.read_int(address, 4)
    return got


def first_tick_difference():
    """Builds the tick group's trace ELF, runs it, and names the first step of
    the script where the firmware's Robot and shared/'s differ."""
    make = shutil.which("make")
    done = subprocess.run([make, "-C", str(HARNESS_DIR), "bench-trace", "PYTHON=" + sys.executable],
                          capture_output=True, text=True, timeout=BUILD_TIMEOUT_S)
    if done.returncode != 0:
        return "the trace build failed: " + " | ".join(done.stderr.strip().splitlines()[-2:])
    bench_data = _bench_data()
    ops = bench_data.tick_script()
    with UnoSim(BENCH_BUILD / "tick_trace.elf") as sim:
        sim.uart_send(bench_data.tick_stream(ops))
        got = bytearray()
        while sim.cycle < BENCH_LIMIT_CYCLES:
            reason = sim.run(CHUNK_CYCLES)
            got += sim.uart_receive()
            if reason != "done":
                break
    at = 0
    scenario = -1
    for index, (op, want) in enumerate(zip(ops, bench_data.tick_trace(ops))):
        if op[0] == "P":
            scenario += 1
        here = bytes(got[at:at + len(want)])
        if here != want:
            return ("step %d (%s at %d ms of %r): the firmware gave %s, shared/ %s"
                    % (index, {"B": "bytes received", "T": "a tick"}[op[0]], op[1],
                       bench_data.TICK_SCENARIOS[scenario], here.hex(), want.hex()))
        at += len(want)
    return "no step differs in the trace build (only the timed build does)"


def _control_steps():
    """(scenario, sent telemetry) of each control tick of the tick script, in
    order, as shared/'s Robot runs it (the firmware's hash agrees)."""
    bench_data = _bench_data()
    ops = bench_data.tick_script()
    out = []
    scenario = -1
    for op, step in zip(ops, bench_data.tick_trace(ops)):
        if op[0] == "P":
            scenario += 1
        elif op[0] == "T" and step[-1] == 1:          # the trace's ticked flag
            out.append((bench_data.TICK_SCENARIOS[scenario], len(step) > 2 + 5))
    return out


def _by_scenario(intervals):
    """The control ticks' figures per drive scenario."""
    out = {}
    for interval, (scenario, _) in zip(intervals, _control_steps()):
        out.setdefault(scenario, []).append(interval)
    return {name: stats(values) for name, values in out.items()}


def _by_telemetry(intervals):
    """The control ticks that also sent a telemetry frame, and those that did not."""
    out = {"with telemetry": [], "without": []}
    for interval, (_, telemetry) in zip(intervals, _control_steps()):
        out["with telemetry" if telemetry else "without"].append(interval)
    return {name: stats(values) for name, values in out.items() if values}


def run_bench(elves):
    """Runs every benchmark ELF; the report (names, stack, correctness)."""
    expected = expected_results()
    report = {"source": "benchmark", "names": {}, "stack": {}, "outputs_match": True,
              "mismatches": []}
    for group, elf in elves.items():
        with UnoSim(elf) as sim:
            names = BENCH_GROUPS[group]
            markers = {name: sim.add_marker(BENCH_MARKERS[name]) for name in names}
            empty = sim.add_marker(EMPTY_MARKER)
            control = sim.add_marker(BENCH_CONTROL_MARKER) if group == "tick" else None
            data = _uart_input(group)
            if sim.uart_send(data) != len(data):
                raise BenchError("the %s script (%d B) does not fit the harness's UART queue"
                                 % (group, len(data)))
            edges = run_to_end(sim)
            overhead = set(marker_intervals(edges, empty))
            if len(overhead) != 1:
                raise BenchError("%s: the empty marker pair took %s cycles, not one constant"
                                 % (elf, sorted(overhead)))
            overhead = overhead.pop()
            for name, index in markers.items():
                if name == "control_tick":
                    calls = [c - overhead for c in marker_intervals(edges, index)]
                    if calls:
                        report["tick_call"] = stats(calls)
                    intervals = [fall - rise - overhead
                                 for rise, fall in control_pulses(edges, index, control)]
                else:
                    intervals = [c - overhead for c in marker_intervals(edges, index)]
                if intervals:
                    report["names"][name] = stats(intervals)
                if name == "control_tick" and intervals:
                    report["control_tick_by_scenario"] = _by_scenario(intervals)
                    report["control_tick_by_telemetry"] = _by_telemetry(intervals)
            got = _read_results(sim, expected[group])
            for key, want in expected[group].items():
                if got[key] != want:
                    report["outputs_match"] = False
                    mismatch = {"elf": str(elf), "value": key, "got": got[key], "want": want}
                    if group == "tick":
                        mismatch["first_difference"] = first_tick_difference()
                    report["mismatches"].append(mismatch)
            report["stack"][group] = sim.stack()
    return report


def control_pulses(edges, tick, control):
    """The TICK pulses during which CONTROL rose: the calls that ran the brain."""
    rises = marker_rises(edges, control)
    out = []
    at = 0
    for rise, fall in marker_pulses(edges, tick):
        while at < len(rises) and rises[at] < rise:
            at += 1
        if at < len(rises) and rises[at] <= fall:
            out.append((rise, fall))
    return out


def sketch_session():
    """What the host sends a sketch, by AVR time: HELLO, telemetry at 50 Hz,
    then a 1,000 mm MOVE, so the later ticks run a motion (the wheels do not
    turn: no plant here, so the controllers work at their limits)."""
    from shared.protocol import frame as fr
    from shared.protocol import messages as m
    plan = [(SKETCH_HELLO_MS, "HELLO", [1]), (SKETCH_HELLO_MS + 10, "SET_TELEMETRY", [50]),
            (SKETCH_MOVE_MS, "MOVE", [1000, 200])]
    out = []
    for seq, (at_ms, name, values) in enumerate(plan, 1):
        spec = m.BY_NAME[name]
        out.append((at_ms, name, bytes(fr.encode_frame(m.COMMAND, seq, spec.msg_id,
                                                       spec.pack(values)))))
    return out


def _replies(data):
    """The sketch's frames by kind: replies named, telemetry counted."""
    from shared.protocol import frame as fr
    from shared.protocol import messages as m
    names = {spec.msg_id: spec.name for spec in m.SPECS}
    replies, telemetry = [], 0
    for frame in fr.FrameDecoder().feed(data):
        if frame.kind == m.TELEMETRY:
            telemetry += 1
        else:
            replies.append(names.get(frame.msg_id, "0x%02x" % frame.msg_id))
    return replies, telemetry


def run_sketch(elf, run_ms=SKETCH_RUN_MS):
    """Runs a sketch's ELF for run_ms of AVR time in 1 ms steps, with the
    sketch_session() commands; its control ticks (cycles, before and after
    the MOVE, and period), every tick() call, what it answered, its stack."""
    session = sketch_session()
    with UnoSim(elf) as sim:
        tick = sim.add_marker(SKETCH_TICK_MARKER)
        control = sim.add_marker(SKETCH_CONTROL_MARKER)
        edges = []
        sent = bytearray()
        for ms in range(run_ms):
            for at_ms, _, data in session:
                if at_ms == ms:
                    sim.uart_send(data)
            reason = sim.run(CYCLES_PER_MS)
            edges.extend(sim.marker_edges())
            sent += sim.uart_receive()
            if reason != "done":
                raise BenchError("%s stopped after %d cycles: %s (PC 0x%04x) %s"
                                 % (elf, sim.cycle, reason, sim.pc, sim.log.strip()[-300:]))
        replies, telemetry = _replies(bytes(sent))
        report = {"source": str(elf), "names": {}, "stack": {"sketch": sim.stack()},
                  "outputs_match": None, "mismatches": [], "run_ms": run_ms,
                  "markers": {"tick": SKETCH_TICK_MARKER, "control": SKETCH_CONTROL_MARKER},
                  "resets": sim.resets,
                  "session": {"sent": [(at, name) for at, name, _ in session],
                              "replies": replies, "telemetry_frames": telemetry}}
    pulses = control_pulses(edges, tick, control)
    if pulses:
        report["names"]["control_tick"] = stats([fall - rise for rise, fall in pulses])
        move_cycle = SKETCH_MOVE_MS * CYCLES_PER_MS
        for phase, chosen in (("before the MOVE", [p for p in pulses if p[0] < move_cycle]),
                              ("after the MOVE", [p for p in pulses if p[0] >= move_cycle])):
            if chosen:
                report.setdefault("control_tick_by_phase", {})[phase] = stats(
                    [fall - rise for rise, fall in chosen])
    if len(pulses) > 1:
        report["control_tick_period"] = stats([b[0] - a[0] for a, b in zip(pulses, pulses[1:])])
        report["first_control_tick_ms"] = pulses[0][0] / CYCLES_PER_MS
    calls = marker_intervals(edges, tick)
    if calls:
        report["tick_call"] = stats(calls)
    return report


def check_budgets(report):
    """Each name's budget and whether it holds."""
    verdicts = {}
    for name, budget in BUDGETS.items():
        figures = report["names"].get(name)
        if figures is None:
            continue
        verdicts[name] = {"budget": budget,
                          "within": all(figures[k] <= v for k, v in budget.items())}
    return verdicts


def as_json(report):
    """The --json document: the four names (each min, median, max, n; null
    when this ELF does not mark it, with the reason), the stack headroom."""
    out = {}
    for name in NAMES:
        figures = report["names"].get(name)
        if figures is None:
            out[name] = None
            out.setdefault("missing", {})[name] = _why_missing(name, report)
        else:
            out[name] = dict(figures)
    out["stack_headroom_bytes"] = min(s["stack_headroom_bytes"] for s in report["stack"].values())
    out["stack"] = report["stack"]
    out["budgets"] = check_budgets(report)
    out["outputs_match_golden"] = report["outputs_match"]
    out["mismatches"] = report["mismatches"]
    out["source"] = report["source"]
    for key in ("scripts", "bench_control_tick", "control_tick_by_scenario", "control_tick_by_telemetry", "control_tick_by_phase",
                "first_control_tick_ms", "session", "control_tick_period", "tick_call", "run_ms",
                "markers", "resets"):
        if key in report:
            out[key] = report[key]
    out["clock_hz"] = CYCLES_PER_MS * 1000
    return out


def _why_missing(name, report):
    if report["source"] != "benchmark":
        return "not marked in a sketch (only its control ticks are, on %s and %s)" % (
            SKETCH_TICK_MARKER, SKETCH_CONTROL_MARKER)
    return "no marked interval came back"


def print_table(report, out=None):
    out = out or sys.stdout
    budgets = check_budgets(report)
    print("%-18s %6s %7s %8s %7s  %s" % ("cycles", "n", "min", "median", "max", "budget"),
          file=out)
    for name in NAMES:
        figures = report["names"].get(name)
        if figures is None:
            print("%-18s %s" % (name, "-- " + _why_missing(name, report)), file=out)
            continue
        verdict = budgets.get(name)
        budget = ""
        if verdict:
            budget = ", ".join("%s <= %s" % (k, format(v, ",")) for k, v in verdict["budget"].items())
            budget += "  ok" if verdict["within"] else "  MISSED"
        print("%-18s %6d %7d %8g %7d  %s" % (name, figures["n"], figures["min"], figures["median"],
                                             figures["max"], budget), file=out)
    split = report.get("control_tick_by_telemetry", {})
    for part, c in (split.items() if len(split) > 1 else ()):
        print("  control_tick, %-44s n %4d  min %5d  median %7g  max %5d"
              % (part, c["n"], c["min"], c["median"], c["max"]), file=out)
    for part, c in report.get("control_tick_by_phase", {}).items():
        print("  control_tick, %-44s n %4d  min %5d  median %7g  max %5d"
              % (part, c["n"], c["min"], c["median"], c["max"]), file=out)
    for scenario, c in report.get("control_tick_by_scenario", {}).items():
        print("  control_tick, %-44s n %4d  min %5d  median %7g  max %5d"
              % (scenario, c["n"], c["min"], c["median"], c["max"]), file=out)
    if "tick_call" in report:
        c = report["tick_call"]
        print("every tick() call (TICK high): n %d, min %d, median %g, max %d cycles"
              % (c["n"], c["min"], c["median"], c["max"]), file=out)
    if "session" in report:
        s = report["session"]
        print("sent %s; replies %s; %d telemetry frames"
              % (", ".join("%s at %d ms" % (name, at) for at, name in s["sent"]),
                 ", ".join(s["replies"]) or "none", s["telemetry_frames"]), file=out)
    if "control_tick_period" in report:
        p = report["control_tick_period"]
        print("control tick period: min %d, median %g, max %d cycles (%g ms)"
              % (p["min"], p["median"], p["max"], p["median"] / CYCLES_PER_MS), file=out)
    for group, s in report["stack"].items():
        print("stack (%s): %d B used, %d B headroom above static RAM (ends 0x%04x)"
              % (group, s["stack_used_bytes"], s["stack_headroom_bytes"], s["static_end"]),
              file=out)
    if report["outputs_match"] is not None:
        print("outputs match the golden vectors: %s" % ("yes" if report["outputs_match"] else
                                                        "NO: %s" % report["mismatches"]), file=out)


DEFAULT_SCRIPTS = 200
SKETCH_DIR = HARNESS_DIR.parent.parent / "firmware_arduino"


def build_sketch():
    """The shipped sketch's ELF (make -C firmware_arduino)."""
    make = shutil.which("make")
    if not make:
        raise BenchError("make not found: apt-get install make")
    done = subprocess.run([make, "-C", str(SKETCH_DIR)], capture_output=True, text=True,
                          timeout=BUILD_TIMEOUT_S)
    if done.returncode != 0:
        tail = " | ".join((done.stderr or done.stdout).strip().splitlines()[-4:])
        raise BenchError("`make -C firmware_arduino` failed: %s" % tail)
    return SKETCH_DIR / "build" / "alex.elf"


def _is_sketch(elf):
    """Whether the ELF is ALEX's sketch (it has the Robot object)."""
    with UnoSim(elf) as sim:
        try:
            sim.symbol("_ZL5robot")
            return True
        except Exception:
            pass
    from host.sim.avr.firmware_layout import robot_fields
    try:
        robot_fields(elf)
        return True
    except AlexError:
        return False


def _check_writable(path):
    if os.path.isdir(path):
        raise AlexError("cannot write %s: it is a directory" % path)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise AlexError("cannot write %s: no folder %s" % (path, folder))
    if not os.access(folder, os.W_OK):
        raise AlexError("cannot write %s: its folder %s is not writable" % (path, folder))


def cycles_command(args):
    """`alex firmware cycles`: args has .elf (None: the benchmark) and .json
    (None: no file). Prints the table; returns the exit code."""
    json_path = getattr(args, "json", None)
    if json_path:
        _check_writable(json_path)
    elf = getattr(args, "elf", None)
    scripts = getattr(args, "scripts", None) or DEFAULT_SCRIPTS
    seed = getattr(args, "seed", None)
    if elf:
        report = run_sketch(Path(elf))
        sketch = Path(elf)
    else:
        report = run_bench(build_bench(getattr(args, "opt", None)))
        if "control_tick" in report["names"]:
            report["bench_control_tick"] = report["names"].pop("control_tick")
        sketch = build_sketch()
    if _is_sketch(sketch):
        seeds = [seed] if seed is not None else list(range(getattr(args, "first_seed", 0) or 0,
                                                           (getattr(args, "first_seed", 0) or 0)
                                                           + scripts))
        from host.firmware import tick_scripts
        sweep = tick_scripts.sweep(sketch, seeds)
        report["scripts"] = sweep
        # the budget's figure: from the clock's interrupt, the stricter one
        report["names"]["control_tick"] = {"n": sweep["n"], "min": sweep["min"],
                                           "median": sweep["median"], "max": sweep["max"]}
    print_table(report)
    if "scripts" in report:
        w = report["scripts"]
        print("control ticks of %d seeded scripts (seeds %d-%d, %d ms each): from the pass's "
              "start to motors_write's end, max %d (seed %d); from the clock's interrupt "
              "(a pass late behind a long command counts its delay), min %d, median %g, max %d "
              "(seed %d at %d ms, %d cycles late); control periods %d-%d cycles; late ticks "
              "for the co-simulation's lockstep %d; replay: alex firmware cycles --seed N"
              % (w["scripts"], w["seeds"][0], w["seeds"][1], w["script_ms"], w["pass"]["max"],
                 w["pass"]["worst_seed"], w["min"], w["median"], w["max"], w["worst_seed"],
                 w["worst_ms"], w["worst_late_cycles"], w["period"]["min"], w["period"]["max"],
                 w["late_ticks"]))
    if json_path:
        try:
            Path(json_path).write_text(json.dumps(as_json(report), indent=2) + "\n")
        except OSError as error:
            raise AlexError("cannot write %s: %s" % (json_path, error.strerror or error)) from None
    missed = [name for name, v in check_budgets(report).items() if not v["within"]]
    return 1 if report["outputs_match"] is False or missed else 0


if __name__ == "__main__":
    import argparse
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--elf")
    parser.add_argument("--json")
    parser.add_argument("--opt", help="avr-g++ flags of the benchmark build")
    try:
        sys.exit(cycles_command(parser.parse_args()))
    except AlexError as error:
        print("alex: %s" % error, file=sys.stderr)
        sys.exit(2)
