"""`alex console` as the operator uses it: scripts, stdin, --record, bad input, Ctrl-C."""
import csv
import os
import signal
import subprocess
import sys

from conftest import REPO_ROOT, run_alex
from test_peer import readline_within, start_peer, stop_peer


def script(tmp_path, text):
    path = tmp_path / "mission.txt"
    path.write_text(text)
    return str(path)


def test_a_good_script_runs_every_command_and_exits_0(tmp_path):
    path = script(tmp_path, "ping\nf 200 400\nwait\nb 100 400\nwait\nl 90 180\nwait\n"
                            "r 45 180\nwait\ngoto LF 300\nwait\nstatus\ngains\nparams\nclear\nstop\n")
    result = run_alex(["console", "alexpeer://", "--script", path])
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stderr == ""
    out = result.stdout
    assert out.count("ok") >= 7
    assert "state IDLE" in out and "forward  kp_f 8  ki_f 0.00100708  kd_f 1" in out
    assert "steering kp_a 20  ki_a 0  kd_a 1.35" in out
    assert "wheel_diameter_um 65000" in out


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
        assert readline_within(console.stdout, 10).strip() == "> f 3000 100"
        assert readline_within(console.stdout, 10).strip() == "ok"
        console.send_signal(signal.SIGINT)  # the operator hits Ctrl-C
        code = console.wait(timeout=10)
        err = console.stderr.read()
        assert code == 130
        assert "interrupted: STOP sent and acknowledged" in err
    finally:
        stop_peer(peer)
    log = peer.stderr.read().splitlines()
    moves = [i for i, line in enumerate(log) if line.startswith("peer: MOVE")]
    stops = [i for i, line in enumerate(log) if line.startswith("peer: STOP")]
    assert moves and stops and stops[0] > moves[0]


def test_the_cli_lists_console_and_peer():
    result = run_alex(["--help"])
    assert "console" in result.stdout and "peer" in result.stdout
    result = run_alex(["peer"])
    assert result.returncode == 2 and "--pty" in result.stderr
