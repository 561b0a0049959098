"""`alex peer --pty` as a user runs it: a real pty, pyserial on the other end."""
import os
import select
import signal
import subprocess
import sys
import time

import pytest
import serial

from conftest import REPO_ROOT
from host.link import NackError, Session
from shared.protocol import frame as fr
from shared.protocol import messages as m


def start_peer(*extra):
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.Popen([sys.executable, "-m", "host", "peer", "--pty", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=str(REPO_ROOT), env=env)
    path = readline_within(proc.stdout, 10)
    return proc, path


def readline_within(stream, timeout_s):
    """One line, or a failure after timeout_s: a test never hangs on a pipe."""
    ready, _, _ = select.select([stream], [], [], timeout_s)
    assert ready, "no output within %.0f s" % timeout_s
    return stream.readline().rstrip("\n")


def stop_peer(proc, sig=signal.SIGTERM):
    proc.send_signal(sig)
    try:
        return proc.wait(timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()


def test_first_line_is_the_pty_path_alone_and_sigterm_ends_it_cleanly():
    proc, path = start_peer()
    try:
        assert path.startswith("/dev/") and " " not in path and os.path.exists(path)
        port = serial.Serial(path, 115200, timeout=1)
        ping = m.BY_NAME["PING"]
        port.write(b"\x00" + fr.encode_frame(m.COMMAND, 42, ping.msg_id))
        reply = b""
        deadline = time.monotonic() + 3
        while (not reply.endswith(b"\x00") or len(reply) < 2) and time.monotonic() < deadline:
            reply += port.read(1)
        assert reply[0] == 0  # the peer's first frame after boot comes after one 0x00
        frames = fr.FrameDecoder().feed(reply)
        assert [(f.seq, m.BY_ID[f.msg_id].name) for f in frames] == [(42, "ACK")]
        port.close()
    finally:
        code = stop_peer(proc)
    assert code == 0
    assert proc.stderr.read() == ""


def test_sigint_ends_it_cleanly_too():
    proc, path = start_peer("--verbose")
    assert os.path.exists(path)
    assert stop_peer(proc, signal.SIGINT) == 0
    assert "peer: stopped" in proc.stderr.read()


def test_session_over_the_pty_and_a_second_client_after_the_first(tmp_path):
    link = str(tmp_path / "alex-tty")
    proc, path = start_peer("--link", link)
    try:
        assert os.path.realpath(link) == os.path.realpath(path)
        with Session(link, timeout_s=0.3) as robot:
            assert robot.ping().name == "ACK"
            robot.move(100, 200)
        with Session(path, timeout_s=0.3) as robot:  # the peer serves the next client
            assert robot.status()["state_name"] == "STOPPED"  # the first close sent STOP
    finally:
        assert stop_peer(proc) == 0
    assert not os.path.exists(link)


def test_a_held_wheel_drives_the_autopilot_into_disconnected():
    proc, path = start_peer("--hold", "right")
    try:
        with Session(path, timeout_s=0.3) as robot:
            robot.move(1000, 200)
            deadline = time.monotonic() + 3
            while robot.status()["state_name"] != "DISCONNECTED" and time.monotonic() < deadline:
                time.sleep(0.02)
            with pytest.raises(NackError, match="disconnected"):
                robot.turn(90)
            robot.clear()
            assert robot.status()["state_name"] == "IDLE"
    finally:
        stop_peer(proc)


def test_reconnects_when_the_board_goes_away_and_comes_back(tmp_path):
    link = str(tmp_path / "alex-tty")
    proc, _ = start_peer("--link", link)
    robot = Session(link, timeout_s=0.2, heartbeat_s=0.1, reconnect_timeout_s=8)
    try:
        robot.open()
        assert robot.ping().name == "ACK"
        stop_peer(proc)                       # unplugged
        proc, _ = start_peer("--link", link)  # plugged back (a new pty, the same link)
        deadline = time.monotonic() + 8
        while robot.stats.reconnects == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert robot.stats.reconnects >= 1
        assert robot.ping().name == "ACK"
    finally:
        robot.close()
        stop_peer(proc)


def test_link_replaces_only_a_symlink_and_refuses_anything_else(tmp_path):
    from conftest import run_alex
    regular = tmp_path / "notes.txt"
    regular.write_text("keep me")
    (tmp_path / "adir").mkdir()
    for path, message in [
            (regular, "a file is there, and only a symlink would be replaced"),
            (tmp_path / "adir", "a directory is there, and only a symlink would be replaced"),
            (tmp_path / "missing" / "tty", "cannot make the symlink: No such file or directory")]:
        result = run_alex(["peer", "--pty", "--link", str(path)], timeout=20)
        assert result.returncode == 2, result.stderr
        assert result.stderr.startswith("alex: error: --link %s: " % path)
        assert message in result.stderr and "Traceback" not in result.stderr
        assert result.stdout == ""
    assert regular.read_text() == "keep me"
    stale = tmp_path / "alex-tty"
    stale.symlink_to("/dev/pts/nonexistent")  # left by a peer that was killed
    proc, path = start_peer("--link", str(stale))
    try:
        assert os.path.islink(stale) and os.readlink(stale) == path
        with Session(str(stale), timeout_s=0.2, heartbeat_s=0) as robot:
            assert robot.ping().name == "ACK"
    finally:
        assert stop_peer(proc) == 0
    assert not os.path.lexists(stale)  # the peer removes its own link


def test_a_vanished_port_is_reported_once_and_commands_fail_fast(tmp_path):
    from host.link import LinkLost
    link = str(tmp_path / "alex-tty")
    proc, _ = start_peer("--link", link)
    events = []
    robot = Session(link, timeout_s=0.1, retries=1, heartbeat_s=0.1, reconnect_timeout_s=1.0,
                    connect_timeout_s=0.5, on_event=events.append)
    try:
        robot.open()
        assert robot.ping().name == "ACK"
        stop_peer(proc)  # unplugged, and it stays away
        deadline = time.monotonic() + 3
        while not events and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(1.5)  # beyond one reconnect window
        for _ in range(3):
            start = time.monotonic()
            with pytest.raises(LinkLost, match="could not reconnect; still trying"):
                robot.ping()
            assert time.monotonic() - start < 0.3  # no second window, no silent wait
        lost = [e for e in events if e.startswith("link lost")]
        assert len(lost) == 1 and "reconnecting for up to 1 s..." in lost[0], events
        proc, _ = start_peer("--link", link)  # plugged back: the background retry finds it
        deadline = time.monotonic() + 5
        while robot.stats.reconnects == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert robot.ping().name == "ACK"
        assert any(e.startswith("link back: reconnected") for e in events), events
    finally:
        robot.close()
        stop_peer(proc)
