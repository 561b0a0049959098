"""A motion that cannot move is not reported done (issue 18 item 7): when no
wheel moves for config.STALL_MS while one is driven (a flat battery, the
motors' supply off, both wheels blocked), the motion stops as STOPPED with
STATUS.last_error *stalled*, and the console's `wait` (and so `--script`)
reports it as a failure. Both brains; the twin's battery at 1 V."""
import random

import pytest

from conftest import run_alex, send_command
from shared.drive import config
from shared.drive.brain import DriveBrain
from shared.drive.robot import Robot
from shared.protocol import messages as m
from test_cosim import build_sketch

STALLED_LINE = "wait: the motion stalled: no wheel moved for 1.0 s while driven"


def test_a_brain_whose_wheels_never_move_stops_stalled_after_stall_ms():
    for start in ("move", "turn"):
        brain = DriveBrain()
        brain.start_move(300, 200) if start == "move" else brain.start_turn(90, 90)
        now = 0
        while brain.state in m.MOTION_STATES:
            now += config.CONTROL_PERIOD_MS
            brain.tick(now, 0, 0)                 # driven, and nothing turns
            assert now <= config.STALL_MS + config.CONTROL_PERIOD_MS
        assert brain.state == m.STATE_STOPPED and brain.stalled
        assert brain.left_pwm == brain.right_pwm == 0
        # the first tick drives the wheels (its 10 ms count); STALL_MS in, it stops
        assert now == config.STALL_MS


def test_progress_on_either_wheel_restarts_the_count():
    """A seeded sweep: a wheel that creeps a tick every k control ticks (k up
    to STALL_MS' worth) never stalls the motion; one that stops for good does,
    STALL_MS after its last tick. The other wheel held: the disconnect limit
    set out of reach, so only the stall rule can end it early, and the
    whole run within the 10 s the 1,000 mm profile takes."""
    rng = random.Random(18)
    period = config.CONTROL_PERIOD_MS
    for _ in range(40):
        every = rng.randint(1, config.STALL_MS // period - 1)
        moves_for = rng.randint(1, 600 // every)
        brain = DriveBrain(params=config.DriveParams(disconnect_limit_ticks=20000))
        brain.start_move(1000, 100)
        left, now, last_move_ms = 0, 0, None
        for k in range(1, 900):
            now = k * period
            if k <= moves_for * every and k % every == 0:
                left += 1
                last_move_ms = now
            brain.tick(now, left, 0)
            if brain.state not in m.MOTION_STATES:
                break
        assert brain.stalled, (every, moves_for)
        assert now - last_move_ms == config.STALL_MS, (every, moves_for, now, last_move_ms)


def test_status_says_stalled_until_the_next_motion():
    robot = Robot()
    send_command(robot, "HELLO", (3,), 1, 0)
    send_command(robot, "HEARTBEAT", (3, 1000), 2, 0)
    send_command(robot, "MOVE", (200, 200), 3, 1)
    now = 1
    for now in range(2, 1200):
        if now % 80 == 0:
            send_command(robot, "HEARTBEAT", (3, 1000), 4, now)
        robot.tick(now, 0, 0)
    assert robot.status_values(now)[:2] == (m.STATE_STOPPED, m.ERR_STALLED)
    send_command(robot, "MOVE", (200, 200), 5, now)        # the next motion, which can move
    assert robot.status_values(now)[1] == m.ERR_NONE
    for tick in range(1, 300):
        robot.tick(now + tick, tick, tick)
    assert robot.status_values(now + 300)[1] == m.ERR_NONE


@pytest.fixture(scope="module")
def flat_battery(tmp_path_factory):
    path = tmp_path_factory.mktemp("params") / "flat.toml"
    path.write_text("[battery]\nopen_circuit_v = 1.0\n")
    return path


@pytest.mark.parametrize("brain", ["python", "firmware"])
def test_a_robot_on_a_flat_battery_fails_its_script(brain, flat_battery):
    args = ["twin", "--script", "-", "--params", str(flat_battery)]
    if brain == "firmware":
        args += ["--firmware", str(build_sketch())]
    result = run_alex(args, stdin="f 300\nwait\nstatus\n")
    assert result.returncode == 1, result.stdout + result.stderr
    assert "line 2: " + STALLED_LINE in result.stderr
    assert "state STOPPED  last_error stalled  ticks L 0 R 0" in result.stdout


def test_no_motion_stalls_on_a_charged_battery_over_seeded_scripts():
    """The rule's false alarms: 24 seeded scripts of moves, turns and gotos
    on the courses, the default battery: every wait ends IDLE or, on the
    bumps and mazes, DISCONNECTED, never stalled."""
    rng = random.Random(1807)
    stalled = []
    for case in range(24):
        course = rng.choice(("flat", "ramp", "hills", "bumps"))
        lines = []
        for _ in range(3):
            kind = rng.choice(("f", "b", "l", "r", "goto"))
            if kind == "goto":
                lines.append("goto %s" % rng.choice(m.SETPOINTS))
            elif kind in ("f", "b"):
                lines.append("%s %d" % (kind, rng.randint(20, 600)))
            else:
                lines.append("%s %d" % (kind, rng.randint(5, 180)))
            lines += ["wait", "clear"]
        result = run_alex(["twin", "--script", "-", "--course", course, "--seed", str(case)],
                          stdin="\n".join(lines) + "\n")
        if "stalled" in result.stdout + result.stderr:
            stalled.append((case, course, lines))
    assert not stalled, stalled
