"""A pyserial-like port onto a twin on simulated time, and the clock to match.

`alex twin --script` runs the real console and Session over this port, so a
script means what it means against a real Uno, but nothing waits for the
wall clock: write() hands the bytes to the twin and runs it, 1 ms at a time,
until the reply frame is out (at most REPLY_WAIT_MS of simulated time); the
console's `wait` and `sleep` advance the twin through SimClock. The same
script, course and seed give the same trace, byte for byte.

With grid_ms (alex twin --script uses the control period, 10 ms), each
command is sent GRID_PHASE_MS after a grid point (just after a control tick)
and write() returns on the next such point once the reply is in: so what the
host does, and when, does not depend on the brain's UART latency, and the
Python brain and the firmware in simavr (host/sim/avr/firmware_brain.py), which
answer in 1-3 ms, see every command before the same control tick and the
host at the same simulated times (docs/twin.md, "The co-simulation").
"""
import threading

from shared.protocol import frame as framing
from shared.protocol import messages as m

REPLY_WAIT_MS = 200
GRID_PHASE_MS = 1   # the step after a control tick's
SETTLE_WAIT_S = 2.0  # wall time for the reader thread to take what the twin sent


class SimTimePort:
    def __init__(self, twin, reply_wait_ms=REPLY_WAIT_MS, grid_ms=None, slot_ms=None):
        """slot_ms (with grid_ms): write() returns no earlier than slot_ms
        after the command went out, on a grid point: a reply that takes
        longer than one grid period on one brain (behind telemetry in its
        transmit buffer) then moves neither brain's host timeline."""
        self.twin = twin
        self.reply_wait_ms = reply_wait_ms
        self.grid_ms = grid_ms
        self.slot_ms = slot_ms
        self.timeout = 0.02
        self.is_open = True
        self._buffer = bytearray()
        self._cond = threading.Condition()
        self._decoder = framing.FrameDecoder()
        self._lock = threading.Lock()   # one writer/advancer at a time
        self._reader_idle = False       # the reader came back for more and found none

    # -- the host's side ------------------------------------------------------
    def write(self, data):
        with self._lock:
            if self.grid_ms:
                self._to_grid()
            sent_ms = self.twin.now_ms
            self.twin.write(bytes(data))
            waited = 0
            while waited < self.reply_wait_ms:
                self.twin.run_ms(1)
                waited += 1
                if self._collect():
                    break
            if self.grid_ms:
                self._to_grid()
                if self.slot_ms and self.twin.now_ms - sent_ms < self.slot_ms:
                    self.twin.run_ms(sent_ms + self.slot_ms - self.twin.now_ms)
                    self._collect()
        return len(data)

    def _to_grid(self):
        behind = (GRID_PHASE_MS - self.twin.now_ms) % self.grid_ms
        if behind:
            self.twin.run_ms(behind)
            self._collect()

    def advance_ms(self, duration_ms):
        with self._lock:
            for _ in range(duration_ms // 10):
                self.twin.run_ms(10)
                self._collect()
            self.twin.run_ms(duration_ms % 10)
            self._collect()

    def _collect(self):
        """Moves the robot's bytes to the read buffer; True if a REPLY completed."""
        data = self.twin.read()
        if not data:
            return False
        replied = any(frame.kind == m.REPLY for frame in self._decoder.feed(data))
        with self._cond:
            self._buffer += data
            self._cond.notify_all()
        return replied

    @property
    def in_waiting(self):
        with self._cond:
            return len(self._buffer)

    def read(self, size=1):
        with self._cond:
            if not self._buffer and self.is_open:
                self._reader_idle = True    # all it took before is handled
                self._cond.notify_all()
                self._cond.wait(self.timeout)
            data = bytes(self._buffer[:size])
            del self._buffer[:size]
            if data:
                self._reader_idle = False
            return data

    def settle(self, timeout_s=SETTLE_WAIT_S):
        """Waits (wall time, at most timeout_s) until the reader thread has
        taken and handled every byte the twin sent: simulated time does not
        move meanwhile, so what the host shows next (the latest telemetry
        sample) depends on the simulated time alone, not on how the threads
        ran. True if it settled."""
        with self._cond:
            return self._cond.wait_for(
                lambda: not self.is_open or (not self._buffer and self._reader_idle), timeout_s)

    def reset_input_buffer(self):
        with self._cond:
            self._buffer.clear()

    def flush(self):
        pass

    def cancel_read(self):
        with self._cond:
            self._cond.notify_all()

    def close(self):
        self.is_open = False
        self.cancel_read()


class SimClock:
    """time.monotonic and time.sleep, on the twin's simulated time.

    With a session, a sleep is a present host's: it sends HEARTBEAT every
    heartbeat_ms of simulated time, as the session's thread does on the wall
    clock, so the robot's link watchdog (which guards every motion) sees the
    host that a real console would be."""

    def __init__(self, port, session=None, heartbeat_ms=None):
        self.port = port
        self.session = session
        if heartbeat_ms is None and session is not None:
            # A simulated-time session has no heartbeat thread (heartbeat_s 0):
            # the clock beats at the real host's period.
            heartbeat_ms = (int(round(session.heartbeat_s * 1000))
                            or m.HEARTBEAT_PERIOD_MS)
        self.heartbeat_ms = heartbeat_ms
        self._last_beat_ms = port.twin.now_ms

    def monotonic(self):
        return self.port.twin.now_ms / 1000.0

    def sleep(self, seconds):
        twin = self.port.twin
        end_ms = twin.now_ms + max(0, int(round(seconds * 1000)))
        if self.session is None or not self.heartbeat_ms:
            self.port.advance_ms(end_ms - twin.now_ms)
            return
        while twin.now_ms < end_ms:
            due_ms = self._last_beat_ms + self.heartbeat_ms
            if twin.now_ms >= due_ms:
                self._last_beat_ms = twin.now_ms
                self.session.beat()
                continue
            self.port.advance_ms(min(due_ms, end_ms) - twin.now_ms)
