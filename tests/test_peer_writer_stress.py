"""Replies and telemetry never interleave on the peers' writers (issue 11:
the glitch seen once, a robot-to-host chunk failing its CRC and a PING reply
lost, with telemetry at 500 Hz and back-to-back PINGs)."""
import os
import subprocess
import sys
import threading
import time

import pytest

from conftest import REPO_ROOT
from host.link import Session
from host.sim.loop_peer import PeerLink, open_loop_peer
from shared.protocol import frame as framing
from shared.protocol import messages as m


def command(name, seq, values=()):
    spec = m.BY_NAME[name]
    return b"\x00" + framing.encode_frame(m.COMMAND, seq, spec.msg_id, spec.pack(values))


def test_the_loop_peer_delivers_each_frame_whole_under_a_slow_reader():
    """A deliver() that yields between bytes, as a busy port queue does: the
    reply (from the host's thread) and telemetry (from the clock thread) must
    still arrive one whole frame after another."""
    received = bytearray()
    guard = threading.Lock()

    def slow_deliver(data):
        for i in range(len(data)):
            with guard:
                received.append(data[i])
            time.sleep(0.00005)
    peer = PeerLink(slow_deliver, tick_s=0.001)
    try:
        peer.from_host(command("HELLO", 1, (7,)))
        peer.from_host(command("SET_TELEMETRY", 2, (500,)))
        for i in range(300):
            peer.from_host(command("PING", (3 + i) & 0xFF))
        # The twin answers through its 115200-baud UART: wait for all 302 replies.
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            with guard:
                done = bytes(received).count(b"\x00") >= 2 * 302
            if done and sum(1 for f in framing.FrameDecoder().feed(bytes(received))
                            if f.kind == m.REPLY) >= 302:
                break
            time.sleep(0.05)
    finally:
        peer.close()
    decoder = framing.FrameDecoder()
    frames = list(decoder.feed(bytes(received)))
    replies = [f for f in frames if f.kind == m.REPLY]
    telemetry = [f for f in frames if f.kind == m.TELEMETRY]
    assert decoder.stats()["crc"] == 0 and decoder.stats()["rejects"] == 0
    assert len(replies) == 302 and len(telemetry) > 10


def stress(robot, seconds):
    robot.set_telemetry(500)
    deadline = time.monotonic() + seconds
    pings = 0
    while time.monotonic() < deadline:
        robot.ping()
        pings += 1
    robot.set_telemetry(0)
    return pings, robot.link_stats()


def test_back_to_back_pings_with_telemetry_at_500_hz_over_the_loop_peer():
    port = open_loop_peer()
    try:
        with Session(port=port, timeout_s=0.5, heartbeat_s=0.05) as robot:
            pings, stats = stress(robot, 2.0)
    finally:
        port.alex_peer.close()
        port.close()
    # The twin's UART runs at 115200 baud, which 500 Hz telemetry saturates:
    # replies queue behind it as on a real Uno (the robot skips telemetry that
    # does not fit, without using a sequence number).
    assert pings > 200
    assert stats["crc_errors"] == 0 and stats["resyncs"] == 0
    assert stats["retries"] == 0 and stats["timeouts"] == 0 and stats["lost_telemetry"] == 0


@pytest.mark.skipif(os.name != "posix", reason="the pty peer needs POSIX")
def test_back_to_back_pings_with_telemetry_at_500_hz_over_the_pty_peer_at_115200_baud():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    peer = subprocess.Popen([sys.executable, "-m", "host", "peer", "--pty", "--baud", "115200"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=str(REPO_ROOT), env=env)
    try:
        path = peer.stdout.readline().strip()
        assert path.startswith("/dev/"), peer.stderr.read()
        with Session(path, baudrate=115200, timeout_s=0.5, heartbeat_s=0.2,
                     boot_wait_s=0) as robot:
            pings, stats = stress(robot, 2.0)
    finally:
        peer.terminate()
        peer.wait(timeout=10)
    assert pings > 100
    assert stats["crc_errors"] == 0 and stats["resyncs"] == 0
    assert stats["retries"] == 0 and stats["timeouts"] == 0


@pytest.mark.skipif(os.name != "posix", reason="the pty peer needs POSIX")
def test_the_pty_peers_backlog_trim_keeps_whole_frames():
    """Nobody reads the pty: the backlog is trimmed, by whole frames only, so
    what is sent later never starts with the tail of a frame (a CRC reject)."""
    from host.sim.peer import MAX_BACKLOG_BYTES, PtyPeer
    from host.sim.build import make_twin
    peer = PtyPeer(make_twin())
    try:
        seq = 0
        while len(peer.backlog) <= 3 * MAX_BACKLOG_BYTES:
            seq += 1
            peer.backlog += command("PING", seq & 0xFF) + command("HEARTBEAT", seq & 0xFF, (1, 5))
        peer._flush()
        assert 0 < len(peer.backlog) <= MAX_BACKLOG_BYTES
        decoder = framing.FrameDecoder()
        frames = list(decoder.feed(bytes(peer.backlog)))
        assert frames and decoder.stats()["rejects"] == 0
    finally:
        peer.close()
