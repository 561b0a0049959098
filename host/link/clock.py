"""The link's clock: monotonic() and sleep(), one object that Session hands
to every part (the handshake's deadlines, the heartbeat's period, the
reconnect window, the transport's boot wait and read retries), as
simple-pid takes a time_fn. WALL_CLOCK is the time module's; the twin's
SimClock (host/sim/sim_port.py) has the same two methods on simulated time,
and a test may pass any object with them (tests/test_link_clock.py).

What still waits on the wall: a command's reply (a threading.Event the
reader thread sets), and the reader's own polling."""
import time


class WallClock:
    """time.monotonic and time.sleep."""

    @staticmethod
    def monotonic():
        return time.monotonic()

    @staticmethod
    def sleep(seconds):
        time.sleep(seconds)


WALL_CLOCK = WallClock()
