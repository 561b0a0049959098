"""A second host's HELLO is detected and reported, not taken for a robot
reset, and the two hosts do not steal the session from each other forever
(issue 11: "A second console on the same pty makes the first print a false
robot reset"; docs/protocol.md on HELLO's side effects)."""
import time

import pytest

from host.link import Session, SessionTaken
from host.sim.loop_peer import open_loop_peer
from shared.protocol import frame as framing
from shared.protocol import messages as m


@pytest.fixture
def port():
    port = open_loop_peer()
    time.sleep(0.1)         # the robot was up before we connected, as a robot is
    yield port
    port.alex_peer.close()
    port.close()


def other_host_says_hello(port, session_id, seq=7):
    """What a second host on the same line sends; its VERSION reply reaches
    our reader too, as it would on a shared pty (and is unmatched)."""
    spec = m.BY_NAME["HELLO"]
    port.alex_peer.from_host(b"\x00" + framing.encode_frame(m.COMMAND, seq, spec.msg_id,
                                                             spec.pack((session_id,))))


def wait_for(condition, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.02)
    return condition()


def test_another_hosts_hello_is_reported_and_not_fought_over(port):
    events = []
    robot = Session(port=port, timeout_s=0.2, heartbeat_s=0.1, on_event=events.append)
    robot.open()
    try:
        time.sleep(0.15)           # some heartbeats of our own session first
        other = (robot.session_id % 0xFFFF) + 1
        other_host_says_hello(port, other)
        assert wait_for(lambda: robot.stats.sessions_taken == 1)
        assert robot.stats.resets_detected == 0
        assert any("another host said HELLO" in e for e in events)
        assert not any("the robot reset" in e for e in events)
        time.sleep(0.5)             # five heartbeat periods: no HELLO back
        assert port.alex_peer.responder.session_id == other
        with pytest.raises(SessionTaken, match="another host"):
            robot.move(100, 100)
        assert robot.stop().name == "ACK"      # an operator's STOP still goes out
    finally:
        robot.close()
    assert port.alex_peer.responder.executed.get("STOP", 0) == 1   # none added on close


def test_a_real_reset_is_still_a_reset(port):
    events = []
    with Session(port=port, timeout_s=0.2, heartbeat_s=0.1, on_event=events.append) as robot:
        time.sleep(0.2)
        port.alex_peer.reset_board()
        assert wait_for(lambda: robot.stats.resets_detected == 1)
        assert robot.stats.sessions_taken == 0
        assert robot.ping().name == "ACK" and robot.move(100, 100).name == "ACK"
    assert any("the robot reset" in e for e in events)


def test_a_reset_while_the_hosts_clock_stood_still_is_still_a_reset(port):
    """A laptop suspended: its monotonic clock stops while the robot runs on
    (here: our HELLO looks a long way off in the host's time). The robot's own
    clock, below what its STATUS said since our HELLO, tells it restarted."""
    events = []
    with Session(port=port, timeout_s=0.2, heartbeat_s=0.1, on_event=events.append) as robot:
        time.sleep(0.3)
        assert robot.status()["uptime_ms"] >= 300
        robot._hello_time = time.monotonic() + 3600.0
        port.alex_peer.reset_board()
        assert wait_for(lambda: robot.stats.resets_detected == 1)
        assert robot.stats.sessions_taken == 0
        assert robot.move(100, 100).name == "ACK"
    assert any("the robot reset" in e for e in events)
    assert not any("another host said HELLO" in e for e in events)
