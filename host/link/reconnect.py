"""A link that went down: how it is noticed (_lost), how a command fails
fast once the link has been down longer than one reconnect window, and how
the port is reopened and HELLOed until it comes back."""
from host.link.errors import LinkError, LinkLost
from host.link.handshake import MET_REBOOTED


class Reconnect:
    """Mixed into Session, which provides transport, _handshake(), _event(),
    the lock and the link state these methods read and set."""

    def _fail_fast(self):
        """Raises LinkLost at once if the link has been down longer than one
        reconnect window: a command then fails in no time instead of waiting
        out another window (the heartbeat thread keeps trying meanwhile)."""
        if self._connected or self._closing or not self.auto_reconnect:
            return
        lost_at = self._lost_at
        if lost_at is not None and self.clock.monotonic() - lost_at > self.reconnect_timeout_s:
            raise LinkLost("lost the robot on %s %.0f s ago (%s) and could not reconnect; "
                           "still trying in the background: check the cable and the power" % (
                               self.url, self.clock.monotonic() - lost_at, self.loss_reason))

    def _ensure_connected(self):
        if self._connected:
            return
        if self._closing:
            raise LinkLost("the session is closed")
        if not self.auto_reconnect:
            raise LinkLost("not connected to %s" % (self.url or "the robot"))
        self._fail_fast()
        if self._lost_at is None:
            self._lost("not connected")
        remaining = self.reconnect_timeout_s - (self.clock.monotonic() - self._lost_at)
        self._reconnect(max(0.5, remaining))

    def _reconnect_in_background(self):
        """The heartbeat thread's try while the link is down."""
        if self._lost_at is None:
            self._lost("not connected")
        self._reconnect(self.reconnect_timeout_s)

    def _reconnect(self, timeout_s):
        """Reopens the port and HELLOs until it works or timeout_s is over.
        The lock is held per attempt only, so a command waiting for it fails
        fast (see _fail_fast) instead of queueing behind the whole window."""
        deadline = self.clock.monotonic() + timeout_s
        last_error = None
        while not self._closing:
            with self._lock:
                if self._connected:
                    return
                try:
                    self._reopen(deadline)
                    return
                except LinkError as error:
                    last_error = error
            if self.clock.monotonic() >= deadline:
                break
            self.clock.sleep(0.2)
        raise LinkLost("lost the robot on %s and could not reconnect within %.0f s (%s)" % (
            self.url, timeout_s, last_error))

    def _reopen(self, deadline):
        self._connected = False
        self.transport.reopen()
        met = self._handshake(min(self.connect_timeout_s, max(0.5, deadline - self.clock.monotonic())))
        self.stats.reconnects += 1
        if met == MET_REBOOTED:
            self.stats.resets_detected += 1
        if self._lost_at is not None:
            self._event("link back: reconnected to %s after %.1f s: %s" % (
                self.url, self.clock.monotonic() - self._lost_at, self.met_words(met)))
        self._lost_at = None

    def _lost(self, why):
        self._connected = False
        if self._lost_at is None and not self._closing:
            self.loss_reason = why
            self._lost_at = self.clock.monotonic()
            if self.auto_reconnect:
                self._event("link lost (%s), reconnecting for up to %.0f s..." % (
                    why, self.reconnect_timeout_s))
            else:
                self._event("link lost (%s)" % why)
