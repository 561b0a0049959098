"""The link takes a clock (host/link/clock.py; issue 19 §3): Session(clock=)
hands one monotonic()/sleep() to every part, so the heartbeat's period and
the handshake's deadlines are counted on it, not on the wall. Here a fake
clock that moves only when the test moves it: the heartbeats a session sends
over a second of it are the period's count, however loaded the machine."""
import threading
import time

from host.link import Session
from host.link.clock import WALL_CLOCK
from host.sim.loop_peer import open_loop_peer

WALL_LIMIT_S = 10.0   # a thread that never comes back fails the test, never hangs it


class SteppedClock:
    """monotonic() is the test's time; sleep() blocks until the test has
    moved it that far. advance() returns once every thread it woke is asleep
    again (each sleeper's deadline lies ahead), so what they did is done."""

    def __init__(self):
        self.now = 100.0
        self._cond = threading.Condition()
        self._deadlines = {}          # thread -> until when it sleeps

    def monotonic(self):
        with self._cond:
            return self.now

    def sleep(self, seconds):
        me = threading.current_thread()
        with self._cond:
            self._deadlines[me] = self.now + seconds
            self._cond.notify_all()
            self._cond.wait_for(lambda: self.now >= self._deadlines[me], WALL_LIMIT_S)
            del self._deadlines[me]
            self._cond.notify_all()

    def advance(self, seconds, sleepers=1):
        with self._cond:
            self.now += seconds
            self._cond.notify_all()
            settled = self._cond.wait_for(
                lambda: len(self._deadlines) >= sleepers
                and all(until > self.now for until in self._deadlines.values()), WALL_LIMIT_S)
            assert settled, "a thread on the clock did not go back to sleep"


def test_the_wall_clock_is_the_time_module():
    before = time.monotonic()
    assert before <= WALL_CLOCK.monotonic() <= time.monotonic()


def test_heartbeats_follow_the_session_s_clock():
    port = open_loop_peer()
    clock = SteppedClock()
    robot = Session(port=port, heartbeat_s=0.08, timeout_s=1.0, clock=clock)
    try:
        robot.open()
        executed = port.alex_peer.responder.executed
        clock.advance(0.001)                      # the heartbeat thread is asleep on it
        first = executed.get("HEARTBEAT", 0)      # the handshake's own
        time.sleep(0.3)                           # wall time passes: no beat comes of it
        assert executed.get("HEARTBEAT", 0) == first
        for _ in range(100):                      # one second of the session's clock
            clock.advance(0.01)
        beats = executed.get("HEARTBEAT", 0) - first
        assert 11 <= beats <= 13, beats           # 1 s / 80 ms = 12.5
    finally:
        robot.close()
        port.alex_peer.close()
        port.close()
