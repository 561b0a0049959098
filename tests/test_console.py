"""`alex console` as the operator uses it: scripts, stdin, --record, bad input, Ctrl-C."""
import csv
import os
import re
import select
import signal
import subprocess
import sys
import time

import pytest

from host.link.gains import gains_from_wire
from shared.drive.config import (DEFAULT_FORWARD_GAINS, DEFAULT_GAINS, DEFAULT_PARAMS,
                                 DEFAULT_STEERING_GAINS, PARAM_FIELDS)
from shared.protocol import messages as m
from conftest import REPO_ROOT, pongs, run_alex, transcript
from test_peer import start_peer, stop_peer


def next_line(console, timeout_s=10):
    """The console's next line of stdout; a failure after timeout_s shows
    what the console said on stderr (a test never hangs on a pipe).

    It reads the pipe's file descriptor itself, keeping what follows the line
    for the next call: select() on console.stdout and then its readline()
    would lose a line to the file object's buffer whenever two lines ("> f
    3000 100" and "ok") arrived together, and the next select() would wait
    for data that has already been read."""
    fd = console.stdout.fileno()
    pending = getattr(console, "pending_stdout", b"")
    deadline = time.monotonic() + timeout_s
    while b"\n" not in pending:
        ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        chunk = os.read(fd, 4096) if ready else b""
        if not chunk:
            console.kill()
            pytest.fail("%s within %.0f s; its stdout so far %r; its stderr:\n%s"
                        % ("no line from the console" if not ready else "the console closed "
                           "its stdout", timeout_s, pending, console.stderr.read()))
        pending += chunk
    line, _, console.pending_stdout = pending.partition(b"\n")
    return line.decode().strip()


def test_next_line_keeps_lines_that_arrive_together():
    """The helper's own check: two lines in one write, then silence."""
    writer = subprocess.Popen([sys.executable, "-c", "import sys, time; "
                               "sys.stdout.write('> f 3000 100\\nok\\n'); sys.stdout.flush(); "
                               "time.sleep(30)"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert next_line(writer, timeout_s=5) == "> f 3000 100"
        assert next_line(writer, timeout_s=1) == "ok"
    finally:
        writer.kill()
        writer.wait()


def assert_peer_stopped_after_moving(peer):
    """The peer's command log (-v) shows a MOVE, then a STOP after it."""
    log = peer.stderr.read().splitlines()
    moves = [i for i, line in enumerate(log) if line.startswith("peer: MOVE")]
    stops = [i for i, line in enumerate(log) if line.startswith("peer: STOP")]
    assert moves and stops and stops[0] > moves[0], "the peer's log:\n" + "\n".join(log)

def script(tmp_path, text):
    path = tmp_path / "mission.txt"
    path.write_text(text)
    return str(path)


def gains_lines(gains):
    """What `gains` prints for these gains (floats, as the wire carries them)."""
    return [
        "forward  kp_f %g  ki_f %g  kd_f %g" % (gains["kp_f"], gains["ki_f"], gains["kd_f"]),
        "steering kp_a %g  ki_a %g  kd_a %g" % (gains["kp_a"], gains["ki_a"], gains["kd_a"]),
        "fuzzy %s  ke %g  kec %g  kp_scale %g  ki_scale %g  kd_scale %g" % (
            "on" if gains["fuzzy"] else "off", gains["ke"], gains["kec"], gains["kp_scale"],
            gains["ki_scale"], gains["kd_scale"])]


def q16(value):
    """The quantisation rule of the wire: the nearest Q16.16 step."""
    return round(value * 65536) / 65536


def test_a_good_script_runs_every_command_and_exits_0(tmp_path):
    commands = ["ping", "f 200 400", "wait", "b 100 400", "wait", "l 90 180", "wait",
                "r 45 180", "wait", "goto LF 300", "wait", "status", "gains", "params", "clear",
                "stop"]
    path = script(tmp_path, "\n".join(commands) + "\n")
    result = run_alex(["console", "alexpeer://", "--script", path])
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stderr == ""
    replies = transcript(result.stdout)
    assert [command for command, _ in replies] == commands
    for command, lines in replies:
        if command in ("f 200 400", "b 100 400", "l 90 180", "r 45 180", "goto LF 300",
                       "clear", "stop"):
            assert lines == ["ok"], command
        elif command == "wait":
            assert lines == ["IDLE"]
    reply = dict(replies)
    assert len(reply["ping"]) == 1 and re.fullmatch(r"pong in \d+\.\d ms", reply["ping"][0])
    assert len(reply["status"]) == 3
    assert reply["status"][0].startswith("state IDLE  last_error none  ticks L ")
    assert reply["status"][1].startswith("robot link: frames ")
    assert reply["status"][2] == "settings at boot: defaults (no saved image)"
    wire = dict(zip(m.BY_NAME["SET_GAINS"].field_names,
                    DEFAULT_GAINS.to_wire()))
    assert reply["gains"] == gains_lines(gains_from_wire(wire))
    assert reply["gains"][:2] == [  # the defaults, quantised to Q16.16 on the way
        "forward  kp_f %g  ki_f %g  kd_f %g" % tuple(q16(g) for g in DEFAULT_FORWARD_GAINS),
        "steering kp_a %g  ki_a %g  kd_a %g" % tuple(q16(g) for g in DEFAULT_STEERING_GAINS)]
    assert reply["params"] == ["  ".join("%s %d" % (name, getattr(DEFAULT_PARAMS, name))
                                         for name in PARAM_FIELDS)]


def test_gains_set_shows_the_gains_as_the_robot_applied_them(tmp_path):
    """A gain that Q16.16 cannot hold exactly comes back as its nearest step,
    and one finer than the robot's binary point (Kd at 2**-8) as the robot's;
    the console shows what the robot applied, after `gains set` and from GET_GAINS."""
    path = script(tmp_path, "gains set ki_f=0.001 kd_a=0.3\ngains\n")
    result = run_alex(["console", "alexpeer://", "--script", path])
    assert result.returncode == 0, result.stdout + result.stderr
    expected = gains_from_wire(dict(zip(m.BY_NAME["SET_GAINS"].field_names,
                                        DEFAULT_GAINS.to_wire())))
    expected.update(ki_f=q16(0.001), kd_a=round(0.3 * 256) / 256.0)
    assert q16(0.001) != 0.001 and q16(0.3) != round(0.3 * 256) / 256.0
    assert transcript(result.stdout) == [("gains set ki_f=0.001 kd_a=0.3", gains_lines(expected)),
                                         ("gains", gains_lines(expected))]


def test_the_fuzzy_switch_takes_the_words_of_the_one_parser(tmp_path):
    path = script(tmp_path, "gains set fuzzy=yes\ngains set fuzzy=OFF\ngains set fuzzy=on\n"
                            "gains set fuzzy=false\ngains set fuzzy=maybe\ngains\n")
    result = run_alex(["console", "alexpeer://", "--script", path])
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [
        "gains: fuzzy takes on or off, e.g. 'gains set fuzzy=on'"]
    switch = [(command, lines[2].split()[:2] if lines else lines)
              for command, lines in transcript(result.stdout)]
    assert switch == [("gains set fuzzy=yes", ["fuzzy", "on"]),
                      ("gains set fuzzy=OFF", ["fuzzy", "off"]),
                      ("gains set fuzzy=on", ["fuzzy", "on"]),
                      ("gains set fuzzy=false", ["fuzzy", "off"]),
                      ("gains set fuzzy=maybe", []),  # refused: nothing sent
                      ("gains", ["fuzzy", "off"])]


def test_commands_on_stdin_run_without_a_prompt():
    result = run_alex(["console", "alexpeer://"], stdin="ping\nstatus\n")
    assert result.returncode == 0, result.stderr
    assert "alex>" not in result.stdout and "pong in" in result.stdout


def test_a_nack_prints_its_error_name_and_fails_the_script(tmp_path):
    path = script(tmp_path, "f 1000\nf 100\nstop\nstatus\n")
    result = run_alex(["console", "alexpeer://", "--script", path])
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [
        "MOVE NACKed: busy [robot MOVING]; a motion is running: wait for it or send STOP"]
    assert "state STOPPED" in result.stdout  # the script went on


def test_bad_input_gets_one_line_each_and_the_console_goes_on(tmp_path):
    lines = ["frobnicate", "f", "f abc", "f 99999", "l -5", "goto XX", "gains set kp=3",
             "gains set kp_f=abc", "params set track_um=x", "telemetry on", "telemetry on 0",
             "wait soon", "ping"]
    result = run_alex(["console", "alexpeer://", "--script", script(tmp_path, "\n".join(lines))])
    assert result.returncode == 1
    errors = result.stderr.strip().splitlines()
    assert len(errors) == len(lines) - 1, errors
    assert errors[0] == "unknown command 'frobnicate': type help for the list"
    assert errors[1].startswith("f: usage: f MM")
    assert errors[2] == "f: the distance in mm must be a whole number, e.g. 'f 200'"
    assert errors[3] == "out of range: MOVE: distance_mm=99999 is out of range -5000..5000"
    assert "goto: no setpoint 'XX': use one of LF L LB F B RF R RB" in errors
    assert "Traceback" not in result.stderr
    assert "pong in" in result.stdout


def test_record_writes_telemetry_csv_with_a_header(tmp_path):
    out = tmp_path / "run.csv"
    path = script(tmp_path, "telemetry on 50\nf 100 200\nsleep 0.6\ntelemetry off\n")
    result = run_alex(["console", "alexpeer://", "--script", path, "--record", str(out)])
    assert result.returncode == 0, result.stderr
    rows = list(csv.reader(out.open()))
    assert rows[0][:5] == ["host_time_s", "seq", "time_ms", "state", "left_ticks"]
    assert len(rows) > 20
    seqs = [int(r[1]) for r in rows[1:]]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    assert max(int(r[4]) for r in rows[1:]) > 80  # the wheels turned


def test_help_lists_the_short_commands():
    result = run_alex(["console", "alexpeer://"], stdin="help\nhelp f\n")
    for word in ("f", "b", "l", "r", "goto", "stop", "status", "gains", "params", "telemetry",
                 "clear"):
        assert word in result.stdout.split()
    assert "forward by MM millimetres" in result.stdout


def test_a_missing_port_is_one_clear_error():
    result = run_alex(["console", "/dev/does-not-exist"])
    assert result.returncode == 2
    assert result.stderr.startswith("alex: error: cannot open /dev/does-not-exist")
    assert "Traceback" not in result.stderr


def test_ctrl_c_sends_stop_before_exiting():
    peer, path = start_peer("--verbose")
    try:
        env = dict(os.environ)
        env["PYTHONPATH"] = str(REPO_ROOT)
        console = subprocess.Popen([sys.executable, "-m", "host", "console", path],
                                   stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True, cwd=str(REPO_ROOT), env=env)
        console.stdin.write("f 3000 100\n")
        console.stdin.flush()
        assert next_line(console) == "> f 3000 100"
        assert next_line(console) == "ok"
        console.send_signal(signal.SIGINT)  # the operator hits Ctrl-C
        code = console.wait(timeout=10)
        err = console.stderr.read()
        assert code == 130
        assert "interrupted: STOP sent and acknowledged" in err
    finally:
        stop_peer(peer)
    assert_peer_stopped_after_moving(peer)


def test_the_cli_lists_console_and_peer():
    result = run_alex(["--help"])
    assert "console" in result.stdout and "peer" in result.stdout
    result = run_alex(["peer"])
    assert result.returncode == 2 and "--pty" in result.stderr




@pytest.mark.parametrize("signame, code", [("SIGTERM", 143), ("SIGHUP", 129)])
def test_sigterm_and_sighup_stop_the_robot_and_keep_the_record(tmp_path, signame, code):
    record = tmp_path / "run.csv"
    peer, path = start_peer("--verbose")
    try:
        env = dict(os.environ)
        env["PYTHONPATH"] = str(REPO_ROOT)
        console = subprocess.Popen(
            [sys.executable, "-m", "host", "console", path, "--record", str(record)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            cwd=str(REPO_ROOT), env=env)
        console.stdin.write("telemetry on 50\n")
        console.stdin.flush()
        assert next_line(console) == "> telemetry on 50"
        assert next_line(console) == "ok"
        # the header is on disk at once, not when the file is closed
        assert record.read_text().startswith("host_time_s,seq,time_ms,state,")
        console.stdin.write("f 3000 100\n")
        console.stdin.flush()
        assert next_line(console) == "> f 3000 100"
        assert next_line(console) == "ok"
        time.sleep(1.0)
        rows_while_running = len(record.read_text().splitlines()) - 1
        # rows reach the disk while the console runs
        assert rows_while_running >= 20, "%d rows after 1 s at 50 Hz" % rows_while_running
        console.send_signal(getattr(signal, signame))
        try:
            exit_code = console.wait(timeout=10)
        except subprocess.TimeoutExpired:
            console.kill()
            exit_code = "none: killed after 10 s"
        err = console.stderr.read()
        # the whole of what the console said, if it did not stop as it should
        assert exit_code == code and "%s: STOP sent and acknowledged" % signame in err \
            and "Traceback" not in err, "exit code %s; the console's stderr:\n%s" % (exit_code, err)
    finally:
        stop_peer(peer)
    assert_peer_stopped_after_moving(peer)
    rows = list(csv.reader(record.open()))
    assert len(rows) - 1 >= rows_while_running and all(len(r) == len(rows[0]) for r in rows)


def test_non_finite_and_unbounded_numbers_are_one_line_each(tmp_path):
    lines = ["sleep inf", "sleep 1e300", "sleep nan", "sleep -1", "sleep 3601",
             "gains set kp_f=nan", "gains set kp_f=inf", "gains set ki_f=1e400",
             "wait inf", "status now", "ping 3", "stats x", "version x", "sleep 0.01", "gains"]
    result = run_alex(["console", "alexpeer://", "--script", script(tmp_path, "\n".join(lines))],
                      timeout=30)
    assert result.returncode == 1
    errors = result.stderr.strip().splitlines()
    assert len(errors) == len(lines) - 2, errors
    assert errors[0] == "sleep: sleep must be a number of seconds from 0 to 3600, e.g. 'sleep 0.5'"
    assert errors[5] == "gains: kp_f needs a finite number, e.g. 'kp_f=8' (got nan)"
    assert errors[7] == "gains: ki_f needs a finite number, e.g. 'ki_f=8' (got 1e400)"
    assert errors[8].startswith("wait: the timeout must be a number of seconds from 0 to 3600")
    assert errors[9] == "status: usage: status" and errors[10] == "ping: usage: ping"
    assert "Traceback" not in result.stderr
    # gains unchanged, the script went on
    assert "forward  kp_f %g " % DEFAULT_FORWARD_GAINS[0] in result.stdout


def test_a_bad_record_path_is_one_clear_error(tmp_path):
    """host/output_path.py's rule: a folder that cannot be made is an error
    before the link is up; a missing one is made when the recording starts."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    result = run_alex(["console", "alexpeer://", "--record", str(blocker / "x.csv")],
                      stdin="ping\n")
    assert result.returncode == 2
    assert result.stderr.startswith("alex: error: cannot write the record file ")
    assert "is a file, not a folder" in result.stderr and "Traceback" not in result.stderr
    made = tmp_path / "no" / "x.csv"
    result = run_alex(["console", "alexpeer://", "--record", str(made)], stdin="ping\n")
    assert result.returncode == 0, result.stderr
    assert made.read_text().startswith("host_time_s,seq,")


def test_a_script_that_is_not_utf8_gets_one_line_for_the_bad_line(tmp_path):
    path = tmp_path / "latin1.txt"
    path.write_bytes(b"ping\n\xe9tat\nping\n")
    result = run_alex(["console", "alexpeer://", "--script", str(path)])
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [
        "unknown command '\ufffdtat': type help for the list"]
    assert pongs(result.stdout) == [("ping", True), ("\ufffdtat", False), ("ping", True)]
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT)
    piped = subprocess.run([sys.executable, "-m", "host", "console", "alexpeer://", "--script", "-"],
                           input=b"ping\n\xe9tat\nping\n", capture_output=True, timeout=60,
                           cwd=str(REPO_ROOT), env=env)
    assert piped.returncode == 1 and b"Traceback" not in piped.stderr, piped.stderr
    assert pongs(piped.stdout.decode()) == [("ping", True), ("\ufffdtat", False), ("ping", True)]


@pytest.mark.parametrize("option, message", [
    (["--timeout", "0"], "--timeout must be a number above 0 and at most 60, got '0'"),
    (["--timeout", "nan"], "--timeout must be a number above 0"),
    (["--timeout", "inf"], "--timeout must be a number above 0"),
    (["--boot-wait", "-1"], "--boot-wait must be a number from 0 to 60, got '-1'"),
    (["--retries", "-1"], "--retries must be from 0 to 100, got -1"),
    (["--speed", "5"], "--speed must be from 10 to 1000, got 5"),
    (["--speed", "fast"], "--speed must be a whole number from 10 to 1000, got 'fast'"),
    (["--turn-speed", "721"], "--turn-speed must be from 5 to 720, got 721"),
    (["--baud", "0"], "the baud rate must be from 50 to 4000000, got 0"),
])
def test_bad_numeric_options_are_refused_by_name(option, message):
    result = run_alex(["console", "alexpeer://", *option], stdin="ping\n", timeout=20)
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr
    assert "pong" not in result.stdout  # refused before connecting


def test_peer_refuses_a_bad_baud_rate():
    result = run_alex(["peer", "--pty", "--baud", "0"], timeout=20)
    assert result.returncode == 2
    assert "the baud rate must be from 50 to 4000000, got 0" in result.stderr


@pytest.mark.parametrize("signame, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_burst_of_signals_still_stops_the_robot_and_exits_by_its_code(tmp_path, signame, code):
    """The operator hammers Ctrl-C (or a supervisor repeats SIGTERM)."""
    path = script(tmp_path, "f 3000 100\nsleep 5\nstatus\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT)
    console = subprocess.Popen([sys.executable, "-m", "host", "console", "alexpeer://",
                                "--script", path], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, cwd=str(REPO_ROOT), env=env)
    try:
        assert next_line(console) == "> f 3000 100"
        assert next_line(console) == "ok"
        time.sleep(0.3)
        for _ in range(5):
            console.send_signal(getattr(signal, signame))
            time.sleep(0.02)
        assert console.wait(timeout=10) == code
    finally:
        if console.poll() is None:
            console.kill()
    err = console.stderr.read()
    assert "STOP sent and acknowledged" in err and "Traceback" not in err
