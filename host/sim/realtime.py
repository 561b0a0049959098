"""The twin on the wall clock, for anything that talks to it as to a real Uno.

RealTimeTwin.advance() runs the twin up to (wall time since start) x speed,
never more than MAX_CATCH_UP_MS at once (a stalled host does not make the
robot jump): after a longer stall (SIGSTOP, a suspended laptop, a loaded
machine) the schedule slips by the stall and the twin resumes at real
time, and on_stall(ms) is told how long it stalled. write() and read() are
thread-safe, so a pty loop or a pyserial URL's clock thread can share one
twin with the host side.
"""
import sys
import threading
import time

MAX_CATCH_UP_MS = 200
# The fastest a wall-clock twin may run: a console's heartbeat (every 80 ms of
# the wall) must reach the robot's 250 ms watchdog, which counts robot time;
# at 2x a beat arrives every 160 ms of it. `alex twin --pty --speed` and the
# alextwin:// URL's speed both stop here (docs/twin.md).
MAX_SPEED = 2.0


def say_stall(stalled_ms):
    print("twin: stalled for %d ms of robot time (the host was stopped or overloaded); "
          "resuming at real time" % stalled_ms, file=sys.stderr, flush=True)


class RealTimeTwin:
    def __init__(self, twin, speed=1.0, clock=time.monotonic, on_stall=say_stall):
        if not speed > 0:
            raise ValueError("speed must be > 0")
        self.twin = twin
        self.speed = speed
        self.clock = clock
        self.on_stall = on_stall
        self.lock = threading.Lock()
        self._start_s = clock()
        self._start_ms = twin.now_ms

    def due_ms(self):
        return self._start_ms + int((self.clock() - self._start_s) * 1000.0 * self.speed)

    def advance(self):
        """Runs the twin to the wall clock; returns the bytes the robot sent meanwhile."""
        with self.lock:
            behind = self.due_ms() - self.twin.now_ms
            if behind > MAX_CATCH_UP_MS:
                # Fell behind (a slow host, a debugger): slip the schedule back
                # by the excess, never burst (due_ms() then runs from here).
                self._start_ms -= behind - MAX_CATCH_UP_MS
                if self.on_stall is not None:
                    self.on_stall(behind - MAX_CATCH_UP_MS)
                behind = MAX_CATCH_UP_MS
            if behind > 0:
                self.twin.run_ms(behind)
            return self.twin.read()

    def write(self, data):
        with self.lock:
            self.twin.write(data)

    def reset_board(self):
        with self.lock:
            self.twin.brain.power_on(self.twin.now_ms)
