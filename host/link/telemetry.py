"""The telemetry stream: frames become samples (dicts); gaps in their
sequence numbers count as lost frames; samples go to a bounded queue read
by telemetry() and, on a thread of its own so that a slow callback never
delays replies, to on_sample."""
import collections
import queue
import threading
import time

from shared.protocol import messages as m


class TelemetryStream:
    def __init__(self, stats, maxlen, on_sample=None):
        self.stats = stats
        self.on_sample = on_sample
        self._queue = collections.deque(maxlen=maxlen)
        self._queue_cond = threading.Condition()
        self._callback_queue = queue.Queue(maxsize=maxlen)
        self._dispatcher = None
        self._last_seq = None
        self.robot_time_ms = None  # the robot's clock in the latest sample since the HELLO

    def restart(self):
        """A new HELLO: the robot numbers telemetry afresh."""
        self._last_seq = None
        self.robot_time_ms = None

    def on_frame(self, frame):
        """Called by the reader thread for every telemetry frame."""
        stats = self.stats
        stats.telemetry += 1
        last = self._last_seq
        if last is not None:
            gap = (frame.seq - last - 1) & 0xFF
            if gap == 0xFF:
                stats.duplicate_telemetry += 1
                return
            stats.lost_telemetry += gap
        self._last_seq = frame.seq
        spec = m.BY_ID[frame.msg_id]
        sample = dict(zip(spec.field_names, spec.unpack(frame.payload)))
        sample["seq"] = frame.seq
        sample["host_time_s"] = time.time()
        self.robot_time_ms = sample["time_ms"]
        if self.on_sample is not None:
            try:
                self._callback_queue.put_nowait(sample)
            except queue.Full:
                stats.dropped_telemetry += 1
        with self._queue_cond:
            if len(self._queue) == self._queue.maxlen:
                stats.dropped_telemetry += 1
            self._queue.append(sample)
            self._queue_cond.notify_all()

    def samples(self, timeout_s):
        """Yields samples until none arrives for timeout_s."""
        while True:
            with self._queue_cond:
                if not self._queue:
                    self._queue_cond.wait(timeout_s)
                if not self._queue:
                    return
                sample = self._queue.popleft()
            yield sample

    def drain(self):
        with self._queue_cond:
            samples = list(self._queue)
            self._queue.clear()
        return samples

    # -- the callback's thread --------------------------------------------
    def start_dispatcher(self, closing):
        """closing(): True once the session closes; samples already queued
        are still delivered then."""
        if self.on_sample is not None and not self._dispatcher:
            self._dispatcher = threading.Thread(target=self._dispatch_loop, args=(closing,),
                                                name="alex-telemetry", daemon=True)
            self._dispatcher.start()

    def join_dispatcher(self):
        dispatcher = self._dispatcher
        if dispatcher:
            dispatcher.join(timeout=2)
        self._dispatcher = None

    def _dispatch_loop(self, closing):
        left = None  # samples still to deliver once closing (telemetry may keep coming)
        while True:
            if closing() and left is None:
                left = self._callback_queue.qsize()
            if left is not None:
                if left <= 0:
                    return
                left -= 1
            try:
                sample = self._callback_queue.get(timeout=0.05)
            except queue.Empty:
                if closing():
                    return
                continue
            self._deliver(sample)

    def _deliver(self, sample):
        callback = self.on_sample
        if callback is None:
            return
        try:
            callback(sample)
        except Exception:
            self.stats.callback_errors += 1
