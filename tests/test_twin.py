"""The twin as users run it: the autopilot on the plant, `alex twin`, the
pty, the URL, determinism, and the rescue mission."""
import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import REPO_ROOT, run_alex, transcript
from host.link import Session
from host.sim.build import make_twin
from host.sim.twin import TRACE_COLUMNS
from shared.drive.config import SETPOINT_PLANS
from shared.protocol import messages as m


def settle(twin, timeout_ms=20000):
    brain = twin.brain.robot.brain
    twin.run_until(lambda t: brain.state in (m.STATE_IDLE, m.STATE_DISCONNECTED), timeout_ms)
    return brain


@pytest.mark.parametrize("index", range(len(m.SETPOINTS)))
def test_the_autopilot_reaches_each_setpoint_on_flat_ground(index):
    """Measured in the plant's truth: within 5 mm and 2 degrees."""
    twin = make_twin("flat", seed=index)
    twin.brain.robot.brain.start_setpoint(index, 200)
    brain = settle(twin)
    assert brain.state == m.STATE_IDLE
    angle_deg, distance_mm = SETPOINT_PLANS[index]
    plant = twin.plant
    position_error = math.hypot(plant.x_mm - distance_mm * math.cos(math.radians(angle_deg)),
                                plant.y_mm - distance_mm * math.sin(math.radians(angle_deg)))
    heading_error = (math.degrees(plant.heading_rad) - angle_deg + 180) % 360 - 180
    assert position_error <= 5 and abs(heading_error) <= 2, m.SETPOINTS[index]


@pytest.mark.parametrize("structure", ["single", "per_wheel"])
def test_a_held_wheel_disconnects_the_autopilot(structure):
    twin = make_twin("flat", structure=structure, hold="left")
    twin.brain.robot.brain.start_move(500, 200)
    brain = settle(twin)
    assert brain.state == m.STATE_DISCONNECTED
    assert brain.left_pwm == brain.right_pwm == 0
    assert twin.plant.left_ticks == 0 and abs(twin.plant.right_ticks) > 40


def script_run(tmp_path, text, *options, name="trace.csv"):
    script = tmp_path / "mission.txt"
    script.write_text(text)
    trace = tmp_path / name
    result = run_alex(["twin", "--script", str(script), "--trace", str(trace), *options])
    return result, trace


def test_a_script_runs_on_simulated_time_and_traces_every_control_tick(tmp_path):
    result, trace = script_run(tmp_path, "f 300\nwait\nl 90\nwait\nstatus\n",
                               "--course", "hills", "--seed", "4")
    assert result.returncode == 0, result.stdout + result.stderr
    replies = transcript(result.stdout)
    assert [(command, lines[:1]) for command, lines in replies] == [
        ("f 300", ["ok"]), ("wait", ["IDLE"]), ("l 90", ["ok"]), ("wait", ["IDLE"]),
        ("status", [replies[-1][1][0]])]
    assert replies[-1][1][0].startswith("state IDLE  last_error none  ")
    rows = trace.read_text().splitlines()
    assert rows[0] == ",".join(TRACE_COLUMNS)
    times = [int(r.split(",")[0]) for r in rows[1:]]
    assert times == list(range(0, 10 * len(times), 10))  # one row per 10 ms control tick
    last = rows[-1].split(",")
    assert abs(int(last[8]) - 90000) < 2000 and abs(float(last[11]) - 90000) < 2000


def test_the_same_seed_gives_byte_identical_traces_and_another_seed_does_not(tmp_path):
    text = "goto LF\nwait\nf 400\nwait\n"
    first = script_run(tmp_path, text, "--course", "maze", "--seed", "7", name="a.csv")[1]
    second = script_run(tmp_path, text, "--course", "maze", "--seed", "7", name="b.csv")[1]
    other = script_run(tmp_path, text, "--course", "maze", "--seed", "8", name="c.csv")[1]
    assert first.read_bytes() == second.read_bytes()
    assert first.read_bytes() != other.read_bytes()


def test_a_bad_script_line_is_an_error_with_its_line_number(tmp_path):
    result, _ = script_run(tmp_path, "ping\nf 100\nfly 3\nstatus\n")
    assert result.returncode == 2
    assert "line 3" in result.stderr and "fly" in result.stderr
    assert "Traceback" not in result.stderr and "state" not in result.stdout
    result = run_alex(["twin", "--script", str(tmp_path / "missing.txt")])
    assert result.returncode == 2 and "cannot read the script" in result.stderr
    result = run_alex(["twin", "--script", "-", "--course", "nowhere"], stdin="ping\n")
    assert result.returncode == 2 and "unknown course" not in result.stdout
    assert "nowhere" in result.stderr and "Traceback" not in result.stderr


def test_the_alextwin_url_serves_a_session_on_the_wall_clock():
    url = "alextwin://?course=hills&seed=5&speed=2&hold=left&build=0x1234"
    with Session(url, heartbeat_s=0) as robot:
        assert robot.version["capabilities"] & m.CAP_FUZZY_PID
        assert robot.version["build_id"] == 0x1234          # the URL's options reach the twin
        peer = robot._port.alex_peer
        assert peer.realtime.speed == 2.0 and peer.twin.plant.course.name == "hills"
        robot.move(100, 200)
        assert robot.status()["state_name"] == "MOVING"
        # the left wheel held: the autopilot disconnects, as it must
        deadline = time.monotonic() + 10
        while robot.status()["state_name"] == "MOVING" and time.monotonic() < deadline:
            time.sleep(0.05)
        assert robot.status()["state_name"] == "DISCONNECTED"
        assert robot.status()["left_ticks"] == 0


def test_the_alextwin_url_refuses_a_speed_past_the_watchdog_s_bound():
    from host.link import LinkLost
    for speed in ("3", "0", "-1"):
        with pytest.raises(LinkLost, match="speed must be > 0 and at most 2"):
            Session("alextwin://?speed=" + speed, heartbeat_s=0).open()


def test_alex_console_drives_the_twin_over_a_real_pty(tmp_path):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    twin = subprocess.Popen([sys.executable, "-m", "host", "twin", "--pty", "--speed", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=str(REPO_ROOT), env=env)
    try:
        from test_peer import readline_within
        path = readline_within(twin.stdout, 10)
        assert path.startswith("/dev/") and " " not in path
        script = tmp_path / "drive.txt"
        script.write_text("version\nf 200\nwait 20\nstatus\n")
        result = run_alex(["console", path, "--script", str(script)], timeout=60)
        assert result.returncode == 0, result.stdout + result.stderr
        assert "fuzzy-pid" in result.stdout and "state IDLE" in result.stdout
        ticks = [w for w in result.stdout.split("ticks L ")[1].split()][:3]
        assert abs(int(ticks[0]) - round(200 * 192 / (math.pi * 65))) <= 1
    finally:
        twin.send_signal(signal.SIGTERM)
        assert twin.wait(timeout=10) == 0


def test_the_rescue_mission_finds_the_victims_and_writes_its_summary(tmp_path):
    out = tmp_path / "out" / "demo.json"   # a folder not made yet, as in the quick start
    result = run_alex(["demo", "--seed", "0", "--json", str(out)], timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads(out.read_text())
    for key in ("victims_expected", "victims_found_correct", "disconnects", "sim_seconds"):
        assert key in summary
    assert summary["victims_expected"] >= 2  # every scene places both victim colours
    # ALEX's fuzzy colour rules on the seed-0 maze find every victim, name its
    # colour, mistake no distractor for one and read every card (the seed's
    # plain thresholds would not: docs/color.md)
    assert summary["victims_found_correct"] == summary["victims_expected"] == 4
    assert summary["false_victims"] == 0
    assert summary["cards_read_correct"] == summary["cards"] > 0
    assert all(v["read"] == v["color"] for v in summary["victims"])
    assert {v["color"] for v in summary["victims"]} == {"red", "green"}
    # the odometry agrees with the plant's truth where each victim was found,
    # and the robot ends near where it was sent
    for victim in summary["victims"]:
        dx, dy = (a - b for a, b in zip(victim["odometry_mm"], victim["position_mm"]))
        assert (dx * dx + dy * dy) ** 0.5 < 25, victim
    assert summary["final_position_error_mm"] < 25
    assert summary["disconnects"] == 0       # ALEX's default on the seed-0 maze
    assert "victims found" in result.stdout and "path" in result.stdout
    assert len(summary["legs"]) == len(summary["path"])


def test_a_demo_output_path_that_cannot_be_written_is_one_line_before_the_run(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    for option, path in (("--plot", blocker / "plot.png"), ("--json", tmp_path)):
        result = run_alex(["demo", option, str(path)], timeout=120)
        assert result.returncode == 2 and "cannot write" in result.stderr
        assert "Traceback" not in result.stderr and "leg" not in result.stdout


def test_the_seeds_single_loop_disconnects_on_the_same_mission(tmp_path):
    """The seed's structure on the seed-0 maze: its one-wheel bumps trip the
    disconnect rule (the operator clears and the mission goes on)."""
    out = tmp_path / "single.json"
    result = run_alex(["demo", "--seed", "0", "--structure", "single", "--json", str(out)],
                      timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads(out.read_text())
    assert summary["structure"] == "single" and summary["disconnects"] > 0
    assert "DISCONNECTED" in result.stdout


def test_the_pty_twin_refuses_a_speed_its_watchdog_cannot_follow():
    """At --speed 3 a console's 80 ms heartbeat is 240 ms of robot time and
    its status polls more: the 250 ms link watchdog would stop motions the
    host is still running (`f 1000` ended STOPPED at 215 mm). So the bound
    is enforced, with the reason."""
    result = run_alex(["twin", "--pty", "--speed", "3"], timeout=30)
    assert result.returncode == 2 and "at most 2" in result.stderr
    assert "Traceback" not in result.stderr
