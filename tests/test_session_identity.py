"""After a reconnect the host says who answered (issue 18 item 2;
docs/protocol.md §6.8): the same robot in the same boot, the same robot
rebooted, or another robot, which gets none of the session's settings
until the operator pushes them. Real twins (`alex twin --pty --link`, each
a process with its own robot) on a real pty, pyserial on the host's side.

And a takeover is named: a HEARTBEAT of the session another host's HELLO
replaced gets NACK *session taken by another host* (code 10)."""
import os
import subprocess
import sys
import time

import pytest

from conftest import REPO_ROOT, send_command
from host.link import Session, SessionTaken
from shared.drive import identity
from shared.drive.robot import Robot
from shared.protocol import messages as m
from test_peer import readline_within, stop_peer

KP_F = 2.5   # a gain the defaults do not have (config.DEFAULT_GAINS: 12 / 8)


def start_twin(link, *extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.Popen([sys.executable, "-m", "host", "twin", "--pty", "--link", link,
                             *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=str(REPO_ROOT), env=env)
    readline_within(proc.stdout, 10)     # the pty's path: the twin serves
    return proc


def wait_for(condition, timeout_s=8.0):
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.05)
    return condition()


def open_session(link, events):
    robot = Session(link, timeout_s=0.2, retries=2, heartbeat_s=0.08, reconnect_timeout_s=10.0,
                    connect_timeout_s=2.0, on_event=events.append)
    robot.open()
    robot.set_gains(kp_f=KP_F)
    assert abs(robot.gains()["kp_f"] - KP_F) < 0.01
    return robot


def link_back(events):
    back = [e for e in events if e.startswith("link back")]
    return back[-1] if back else None


def test_the_same_robot_in_the_same_boot(tmp_path):
    link = str(tmp_path / "alex-tty")
    proc = start_twin(link)
    events = []
    try:
        robot = open_session(link, events)
        first = dict(robot.identity)
        robot._port.close()                  # the host's side dropped, the robot ran on
        assert wait_for(lambda: robot.stats.reconnects == 1)
        assert "the same robot (id %08X), not rebooted" % first["robot_id"] in link_back(events)
        assert robot.identity["boot_count"] == first["boot_count"]
        assert robot.stats.resets_detected == 0 and robot.other_robot is None
        assert abs(robot.gains()["kp_f"] - KP_F) < 0.01
        robot.close()
    finally:
        stop_peer(proc)


def test_another_robot_gets_none_of_the_settings_until_pushed(tmp_path):
    link = str(tmp_path / "alex-tty")
    proc = start_twin(link)
    events = []
    robot = None
    try:
        robot = open_session(link, events)
        first = robot.identity["robot_id"]
        stop_peer(proc)
        proc = start_twin(link)              # another robot on the same link
        assert wait_for(lambda: robot.stats.reconnects == 1)
        words = link_back(events)
        assert "another robot answered" in words and "not id %08X" % first in words, words
        assert robot.identity["robot_id"] != first
        assert robot.other_robot is not None and robot.stats.resets_detected == 0
        assert abs(robot.gains()["kp_f"] - KP_F) > 1.0      # nothing was pushed onto it
        assert robot.push_settings() == ["the gains"]
        assert abs(robot.gains()["kp_f"] - KP_F) < 0.01 and robot.other_robot is None
    finally:
        if robot is not None:
            robot.close()
        stop_peer(proc)


def test_the_same_robot_rebooted(tmp_path):
    link, eeprom = str(tmp_path / "alex-tty"), str(tmp_path / "uno.eeprom")
    proc = start_twin(link, "--eeprom", eeprom)
    events = []
    robot = None
    try:
        robot = open_session(link, events)
        first = dict(robot.identity)
        assert first["boot_count"] == 0        # a blank EEPROM: its id drawn at our HELLO
        stop_peer(proc)
        proc = start_twin(link, "--eeprom", eeprom)   # the board again, powered up again
        assert wait_for(lambda: robot.stats.reconnects == 1)
        words = link_back(events)
        assert "the same robot (id %08X), rebooted (boot 1)" % first["robot_id"] in words, words
        assert robot.stats.resets_detected == 1 and robot.other_robot is None
        assert abs(robot.gains()["kp_f"] - KP_F) < 0.01     # restored: it is ours
    finally:
        if robot is not None:
            robot.close()
        stop_peer(proc)


def test_identity_is_kept_and_the_boot_counted_across_power_ons():
    robot = Robot()
    assert (robot.robot_id, robot.boot_count) == (identity.NO_ROBOT_ID, 0)
    send_command(robot, "HELLO", (7,), 1, 1234)
    drawn = robot.robot_id
    assert drawn != identity.NO_ROBOT_ID and identity.read(robot.storage) == (drawn, 0)
    for boot in range(1, 4):
        robot.power_on(10 * boot)
        assert (robot.robot_id, robot.boot_count) == (drawn, boot)
        send_command(robot, "HELLO", (7,), 2, 99)            # a later HELLO draws nothing
        assert robot.robot_id == drawn
    torn = bytearray(robot.storage)
    torn[identity.IDENTITY_ADDRESS + 4] ^= 0xFF        # a torn record fails its CRC
    assert identity.read(torn) is None


def test_a_heartbeat_of_a_replaced_session_is_named_and_the_host_gives_way():
    robot = Robot()
    send_command(robot, "HEARTBEAT", (5, 0), 1, 0)
    assert robot.endpoint.last_error == m.ERR_NO_SESSION         # no HELLO since boot
    send_command(robot, "HELLO", (5,), 2, 10)
    send_command(robot, "HELLO", (6,), 3, 20)                            # another host's
    send_command(robot, "HEARTBEAT", (5, 0), 4, 30)
    assert robot.endpoint.last_error == m.ERR_SESSION_TAKEN


def test_the_host_that_lost_the_robot_is_told_by_name(tmp_path):
    """On the wire: our console, then another host's HELLO; our next
    heartbeat is NACKed *session taken* and the session gives way at once,
    without asking the robot's uptime (no GET_STATUS)."""
    from host.sim.loop_peer import open_loop_peer
    from test_session_takeover import other_host_says_hello
    port = open_loop_peer()
    events = []
    robot = Session(port=port, timeout_s=0.2, heartbeat_s=0.05, on_event=events.append)
    robot.open()
    try:
        executed = port.alex_peer.responder.executed
        other_host_says_hello(port, (robot.session_id % 0xFFFF) + 1)
        assert wait_for(lambda: robot.stats.sessions_taken == 1, 3.0)
        assert executed.get("GET_STATUS", 0) == 0
        with pytest.raises(SessionTaken, match="another host"):
            robot.move(100, 100)
        assert any("another host said HELLO" in e for e in events)
    finally:
        robot.close()
        port.alex_peer.close()
        port.close()

