"""`alex firmware cycles` (host/firmware/cycles.py): the benchmark firmware
(tools/uno_sim/bench/) builds, runs to its end in the uno_sim harness, gives the
golden integers, and meets its cycle budgets (simavr is deterministic,
so the counts are the same on every run and may be asserted)."""
import argparse
import json
import subprocess

import pytest

from conftest import REPO_ROOT, require_simavr, require_tool
from test_cosim import build_sketch
from host.firmware import cycles
from host.sim.avr.uno_sim import ElfError
from shared.errors import AlexError

FUZZY_VECTORS = REPO_ROOT / "tests" / "vectors" / "fuzzy_pid_uno.json"


@pytest.fixture(scope="module")
def elves():
    require_simavr()
    require_tool("make", "apt-get install make")
    require_tool("avr-g++", "apt-get install gcc-avr avr-libc")
    return cycles.build_bench()


@pytest.fixture(scope="module")
def report(elves):
    return cycles.run_bench(elves)


def golden_updates():
    """Updates the benchmark times, (fuzzy on, fuzzy off): those in auto mode
    (manual mode returns at once)."""
    data = json.loads(FUZZY_VECTORS.read_text())
    counts = [0, 0]
    for case in data["cases"]:
        auto, fuzzy = True, bool(case["config"]["fuzzy"])
        for step in case["steps"]:
            if step[0] == "manual":
                auto = False
            elif step[0] in ("auto", "reset"):
                auto = True
            elif step[0] == "configure":
                fuzzy = bool(step[9])
            elif step[0] == "update" and auto:
                counts[0 if fuzzy else 1] += 1
    return counts


def test_outputs_are_the_golden_integers(report):
    assert report["outputs_match"], report["mismatches"]
    assert report["mismatches"] == []


def test_every_golden_input_is_timed(report):
    _, _, bench_data = cycles._frame_expected()
    fuzzy, pid = golden_updates()
    assert report["names"]["fuzzy_pid_update"]["n"] == fuzzy
    assert report["names"]["pid_step"]["n"] == pid
    assert report["names"]["frame_decode"]["n"] == len(bench_data.frame_stream())


def test_fuzzy_pid_update_budget(report):
    figures = report["names"]["fuzzy_pid_update"]
    assert figures["median"] <= 2500
    assert figures["max"] <= 3000
    # a plausibility floor: the closed form cannot be cheaper than its 3 divisions
    assert figures["min"] > 500


def test_pid_step_budget(report):
    figures = report["names"]["pid_step"]
    assert figures["median"] <= 500
    # three 16 x 16 multiplies and the anti-windup cannot take less
    assert figures["min"] > 100


# docs/benchmarks.md: 596 / 3,516 / 7,941 cycles at the sketch's
# flags (the max: both wheels' fuzzy-PID over hills, odometry in the tick).
def test_control_tick_budget(report):
    assert report["names"]["control_tick"]["max"] <= 160_000 * 5 // 100


def test_frame_decode_per_byte(report):
    figures = report["names"]["frame_decode"]
    # a plain byte is stored; a delimiter checks the whole chunk (CRC, COBS, header)
    assert 10 < figures["min"] < figures["median"] < 200 < figures["max"] < 10_000


def test_a_wrong_output_is_reported_and_fails_the_command(elves, monkeypatch, capsys):
    real = cycles.expected_results

    def off_by_one():
        expected = real()
        expected["fuzzy"]["bench_fuzzy_hash"] ^= 1
        return expected
    monkeypatch.setattr(cycles, "expected_results", off_by_one)
    monkeypatch.setattr(cycles, "build_bench", lambda opt=None: elves)
    assert cycles.cycles_command(argparse.Namespace(elf=None, json=None, scripts=2)) == 1
    assert "outputs match the golden vectors: NO" in capsys.readouterr().out


def test_the_command_prints_a_table_and_writes_json(elves, monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(cycles, "build_bench", lambda opt=None: elves)
    path = tmp_path / "cycles.json"
    code = cycles.cycles_command(argparse.Namespace(elf=None, json=str(path), scripts=3))
    out = capsys.readouterr().out
    data = json.loads(path.read_text())
    for name in cycles.NAMES:
        assert name in data and name in out
        if data[name] is not None:
            assert data[name]["min"] <= data[name]["median"] <= data[name]["max"]
        else:
            assert data["missing"][name]
    assert data["stack_headroom_bytes"] == min(s["stack_headroom_bytes"]
                                               for s in data["stack"].values())
    assert data["stack_headroom_bytes"] > 0
    assert data["outputs_match_golden"] is True
    assert data["scripts"]["scripts"] == 3 and "worst_seed" in data["scripts"]
    assert "--seed N" in out
    assert code == (0 if all(v["within"] for v in data["budgets"].values()) else 1)


def test_named_errors(tmp_path):
    with pytest.raises(ElfError, match="no such file"):
        cycles.cycles_command(argparse.Namespace(elf=str(tmp_path / "alex.elf"), json=None))
    with pytest.raises(AlexError, match="is a directory"):
        cycles.cycles_command(argparse.Namespace(elf=None, json=str(tmp_path)))
    with pytest.raises(AlexError, match="no folder"):
        cycles.cycles_command(argparse.Namespace(elf=None, json=str(tmp_path / "a" / "b.json")))


@pytest.fixture(scope="module")
def ticker():
    require_simavr()
    make = require_tool("make", "apt-get install make")
    require_tool("avr-gcc", "apt-get install gcc-avr avr-libc")
    harness = REPO_ROOT / "tools" / "uno_sim"
    built = subprocess.run([make, "-C", str(harness), "test-programs"], capture_output=True,
                           text=True, timeout=120)
    assert built.returncode == 0, built.stdout + built.stderr
    return harness / "build" / "test" / "ticker.elf"


def test_an_elf_is_read_through_the_sketch_markers(ticker, tmp_path, capsys):
    # ticker.c: TICK (PC0) high for each 1 ms tick, CONTROL (PC1) raised in
    # every 10th, which takes 3,000 cycles more
    report = cycles.run_sketch(ticker, run_ms=300)
    control = report["names"]["control_tick"]
    assert control["n"] == 29 or control["n"] == 30
    assert control["min"] == control["max"]
    assert 4000 <= control["median"] <= 4100
    assert report["tick_call"]["n"] >= 299
    assert report["tick_call"]["min"] < 1100
    period = report["control_tick_period"]
    # simavr's Timer2 and wake-up from idle jitter by a few cycles, never more
    assert abs(period["median"] - 160_000) <= 5
    assert period["max"] - period["min"] <= 10
    assert report["stack"]["sketch"]["stack_used_bytes"] < 64
    path = tmp_path / "sketch.json"
    assert cycles.cycles_command(argparse.Namespace(elf=str(ticker), json=str(path))) == 0
    data = json.loads(path.read_text())
    assert data["control_tick"]["median"] == control["median"]
    assert data["fuzzy_pid_update"] is None and "sketch" in data["missing"]["fuzzy_pid_update"]
    assert "control_tick" in capsys.readouterr().out


@pytest.fixture(scope="module")
def sketch_elf():
    return build_sketch()


def check_sketch_report(report):
    assert report["resets"] == 0                      # no watchdog reset in 1 s
    # it boots (the settings load, the brain's configuration) in a few tens of
    # ms, then the brain runs every 10 ms: the 1 ms clock's interrupt wakes
    # the loop, so a period is 160,000 cycles give or take what else the loop
    # did before the tick
    first_ms = report["first_control_tick_ms"]
    assert first_ms < 100
    ticks = report["names"]["control_tick"]
    assert ticks["n"] >= (report["run_ms"] - first_ms) // 10 - 1
    period = report["control_tick_period"]
    assert period["median"] == 160_000
    assert 160_000 - 2_000 <= period["min"] and period["max"] <= 160_000 + 2_000
    # the session was accepted, and the MOVE made the later ticks work harder
    assert report["session"]["replies"] == ["VERSION", "ACK", "ACK"]
    assert report["session"]["telemetry_frames"] >= 30
    phases = report["control_tick_by_phase"]
    assert phases["after the MOVE"]["median"] > phases["before the MOVE"]["median"]
    stack = report["stack"]["sketch"]
    assert stack["stack_used_bytes"] > 0 and stack["stack_headroom_bytes"] > 0


def test_the_sketch_runs_control_ticks_every_10_ms(sketch_elf):
    check_sketch_report(cycles.run_sketch(sketch_elf, run_ms=1000))


def test_the_sketch_control_tick_budget(sketch_elf):
    # the whole control tick within 5 % of the 10 ms period, as built
    ticks = cycles.run_sketch(sketch_elf, run_ms=200)["names"]["control_tick"]
    assert ticks["max"] <= 160_000 * 5 // 100, ticks


def test_control_tick_outputs_match_shared_robot(report):
    tick_mismatches = [m for m in report["mismatches"] if m["value"] == "bench_tick_hash"]
    assert not tick_mismatches, tick_mismatches
    # every tick() call was timed, and every one that ran the brain (one in 10,
    # as shared/'s Robot says) counted as a control tick
    ops = cycles._bench_data().tick_script()
    calls = sum(1 for op in ops if op[0] == "T")
    assert report["tick_call"]["n"] == calls
    assert report["names"]["control_tick"]["n"] == len(cycles._control_steps()) == calls // 10


def test_the_trace_build_names_the_first_differing_step(elves, monkeypatch):
    bench_data = cycles._bench_data()
    real = bench_data.tick_trace

    def one_step_off(ops):
        steps = real(ops)
        steps[40] = steps[40][:-1] + bytes([steps[40][-1] ^ 1])
        return steps
    monkeypatch.setattr(bench_data, "tick_trace", one_step_off)
    monkeypatch.setattr(cycles, "_bench_data", lambda: bench_data)
    assert cycles.first_tick_difference().startswith("step 40 ")


# The sketch's own control ticks over seeded random command scripts
# (host/firmware/tick_scripts.py): the CLI runs 200 by default; CI runs these.
CI_SCRIPTS = 24


@pytest.fixture(scope="module")
def sweep(sketch_elf):
    from host.firmware import tick_scripts
    return tick_scripts.sweep(sketch_elf, list(range(CI_SCRIPTS)))


def test_the_scripts_run_every_control_tick(sweep):
    assert sweep["scripts"] == CI_SCRIPTS and sweep["resets"] == 0
    assert sweep["n"] >= CI_SCRIPTS * 390            # 400 control ticks in 4 s
    assert sweep["telemetry_frames"] > 0
    assert sweep["pass"]["min"] <= sweep["pass"]["median"] <= sweep["pass"]["max"]


def test_a_seed_replays_its_script(sketch_elf, sweep):
    from host.firmware import tick_scripts
    again = tick_scripts.sweep(sketch_elf, [sweep["pass"]["worst_seed"]], processes=1)
    assert again["pass"]["max"] == sweep["pass"]["max"]


def test_the_worst_control_tick_within_5_percent_of_the_period(sweep):
    """Counted from the clock's interrupt (a pass that starts late, behind a
    command or an earlier pass, counts its delay) to the motors' write."""
    budget = 160_000 * 5 // 100
    assert sweep["max"] <= budget, sweep
    assert sweep["pass"]["max"] <= budget, sweep
    # so every control period is 10 ms within the budget, and no tick was late
    # for the co-simulation's lockstep
    assert 160_000 - budget <= sweep["period"]["min"] <= sweep["period"]["max"] <= 160_000 + budget
    assert sweep["late_ticks"] == 0, sweep


# A reply that waits for room in a full TX ring runs the millisecond's control
# tick in its wait (alex.ino's uart_while_waiting): GET_GAINS and GET_STATUS
# sent together (one write: a host that does not wait for the first reply)
# 4-5 ms before control ticks, while telemetry at 500 Hz keeps the ring full,
# so their ~100 bytes of replies wait past the tick's millisecond.
def test_a_reply_waiting_behind_telemetry_does_not_delay_the_control_tick(sketch_elf):
    from host.sim.avr.uno_sim import CYCLES_PER_MS
    from host.firmware.tick_scripts import _analyse, _frame
    from host.sim.avr.firmware_brain import FirmwareBrain
    from shared.protocol import frame as fr
    from shared.protocol import messages as m

    brain = FirmwareBrain(sketch_elf)          # a late tick raises LateTickError
    stamped, edges, written = [], [], {}
    read_stamped, read_edges = brain.sim.uart_receive_stamped, brain.sim.marker_edges

    def log_stamped():
        got = read_stamped()
        stamped.extend(got)
        return got

    def log_edges():
        got = read_edges()
        edges.extend(got)
        return got
    brain.sim.uart_receive_stamped, brain.sim.marker_edges = log_stamped, log_edges
    plan = {20: ("HELLO", [7]), 40: ("SET_TELEMETRY", [500]), 60: ("MOVE", [3000, 300])}
    for ms in range(100, 3000, 80):
        plan.setdefault(ms, ("HEARTBEAT", [7, 0]))
    for ms in range(205, 3000, 50):           # lands in ms 6 of the control period
        plan[ms] = ("GET_GAINS", [])
    seq, ticks, position = 0, [0, 0], [0.0, 0.0]
    try:
        brain.step(0, 0, 0)
        for ms in range(1, 3000):
            if ms in plan:
                seq = (seq + 1) & 0xFF
                data = b"\x00" + _frame(seq, *plan[ms])
                if plan[ms][0] == "GET_GAINS":
                    written[seq] = brain.sim.cycle
                    seq = (seq + 1) & 0xFF
                    data += _frame(seq, "GET_STATUS", [])
                brain.write(data)
            for w, pwm in enumerate((brain.left_pwm, brain.right_pwm)):
                position[w] += pwm * 1.5 / 1000.0
                ticks[w] = int(position[w])
            brain.step(ms, ticks[0], ticks[1])
            brain.read()
        late, start = brain.late_ticks, brain._t0
    finally:
        brain.close()
    assert late == 0
    timed = _analyse(edges, brain.tick_marker, brain.control_marker, start, 0, 0,
                     bytes(b for _, b in stamped))
    assert timed["telemetry_frames"] > 500     # the ring full: many of the 1,500 due skipped
    assert max(timed["control_tick_cycles"]) <= 160_000 * 5 // 100, timed["worst_ms"]
    rises = [c for c, marker, level in edges if marker == brain.tick_marker and level]
    # Each STATUS reply after a GAINS one: its last byte can enter the 63-byte
    # ring only once the byte 63 places before it has left it, so that pass
    # waited at least until then. A control tick pass that began after the
    # commands went in and before then ran inside the wait.
    decoder = fr.FrameDecoder()
    replies = inside = 0
    for i, (cycle, byte) in enumerate(stamped):
        if decoder.feed_byte(byte) != fr.FRAME or decoder.kind != m.REPLY or \
                decoder.msg_id != m.BY_NAME["STATUS"].msg_id or \
                (decoder.seq - 1) & 0xFF not in written:
            continue
        replies += 1
        queued_by = stamped[i - 63][0] if i >= 63 else 0
        began = written[(decoder.seq - 1) & 0xFF]
        if any(began + 3 * CYCLES_PER_MS < r < queued_by for r in rises):
            inside += 1
    assert replies == len(written)
    assert inside >= len(written) // 2, (inside, len(written))
