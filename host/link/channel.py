"""The command channel: one command in flight at a time, matched by sequence
number and command id; a timeout retransmits the same bytes (same seq, so
the robot re-ACKs and does not execute twice), at most `retries` times; a
NACK for a bad CRC or length retransmits at once. A NACK "no session" (the
board reset) is handed to a recovery step, after which the command is sent
once more."""
import random
import threading

from shared.protocol import messages as m

from host.link.errors import LinkError, LinkLost, LinkTimeout, NackError, OutOfRange

RETRANSMIT_AT_ONCE = (m.ERR_BAD_CRC, m.ERR_BAD_LENGTH)


class Reply:
    def __init__(self, name, fields):
        self.name = name
        self.fields = fields

    def __getitem__(self, key):
        return self.fields[key]

    def __repr__(self):
        return "Reply(%s, %r)" % (self.name, self.fields)


class Pending:
    """The command in flight: the reader thread fills in `reply` and sets `event`."""
    __slots__ = ("seq", "spec", "event", "reply")

    def __init__(self, seq, spec):
        self.seq = seq
        self.spec = spec
        self.event = threading.Event()
        self.reply = None


def command_spec(name, values, validate=True):
    """The command's spec and its values as a tuple, checked against the
    table; raises LinkError or OutOfRange (nothing is sent then)."""
    spec = m.BY_NAME.get(name)
    if spec is None or spec.kind != m.COMMAND:
        raise LinkError("no such command: %s" % name)
    values = tuple(values)
    if len(values) != len(spec.fields):
        raise LinkError("%s takes %d values (%s), got %d" % (
            name, len(spec.fields), ", ".join(spec.field_names), len(values)))
    for index, value in enumerate(values):
        if not isinstance(value, int):
            field = spec.fields[index]
            raise OutOfRange("%s: %s must be a whole number (%d..%d), got %r" % (
                name, field[m.FIELD_NAME], field[m.FIELD_MIN], field[m.FIELD_MAX], value))
    bad = spec.out_of_range(values) if validate else -1
    if bad >= 0:
        field = spec.fields[bad]
        raise OutOfRange("%s: %s=%s is out of range %d..%d" % (
            name, field[m.FIELD_NAME], values[bad], field[m.FIELD_MIN], field[m.FIELD_MAX]))
    return spec, values


class CommandChannel:
    def __init__(self, transport, stats, on_lost):
        self.transport = transport
        self.stats = stats
        self._on_lost = on_lost
        self._seq = random.randrange(256)
        self._pending = None
        self._pending_lock = threading.Lock()

    def request(self, spec, values, retries, timeout_s, recover=None):
        """Sends the command and returns its Reply; raises NackError,
        LinkTimeout, LinkLost. On a NACK "no session" or "session taken",
        recover(name, error) is the explicit recovery step (it raises if the
        robot cannot be had back); the command then goes once more, and a
        second such NACK is raised."""
        try:
            return self.exchange(spec, values, retries, timeout_s)
        except NackError as nack:
            if nack.error not in (m.ERR_NO_SESSION, m.ERR_SESSION_TAKEN) or recover is None:
                raise
            error = nack.error
        recover(spec.name, error)
        return self.exchange(spec, values, retries, timeout_s)

    def exchange(self, spec, values, retries, timeout_s):
        """One command under one sequence number, retransmitted as needed."""
        self._seq = (self._seq + 1) & 0xFF
        seq = self._seq
        wire = self.transport.command_bytes(seq, spec, values)
        attempt = 0
        while True:
            reply = self._send_once(seq, spec, wire, attempt, timeout_s)
            attempt += 1
            if reply is None:
                if attempt > retries:
                    self.stats.timeouts += 1
                    raise LinkTimeout(
                        "no reply to %s after %d attempts of %.2f s: check the cable and "
                        "that the robot is powered" % (spec.name, attempt, timeout_s))
                continue
            result = self._interpret(spec, reply)
            if not isinstance(result, NackError):
                return result
            if result.error not in RETRANSMIT_AT_ONCE or attempt > retries:
                raise result

    def _send_once(self, seq, spec, wire, attempt, timeout_s):
        """Writes the frame and waits for its reply frame (None: none came)."""
        pending = Pending(seq, spec)
        with self._pending_lock:
            self._pending = pending
        try:
            self.transport.write(wire)
        except Exception as error:
            self._on_lost("write failed: %s" % error)
            raise LinkLost("lost the port %s while sending %s: %s" % (
                self.transport.url, spec.name, error)) from None
        self.stats.sent += 1
        if attempt:
            self.stats.retries += 1
        got = pending.event.wait(timeout_s)
        with self._pending_lock:
            self._pending = None
        return pending.reply if got else None

    def on_reply(self, frame):
        """Called by the reader thread for every reply frame."""
        with self._pending_lock:
            pending = self._pending
            if pending is None or pending.seq != frame.seq or pending.reply is not None:
                self.stats.unmatched += 1
                return
            if not self._answers(pending.spec, frame):
                self.stats.unmatched += 1
                return
            self.stats.replies += 1
            pending.reply = frame
            pending.event.set()

    @staticmethod
    def _answers(spec, frame):
        name = m.BY_ID[frame.msg_id].name
        if name in ("ACK", "NACK"):
            return frame.payload[0] == spec.msg_id
        return name == spec.reply

    def _interpret(self, spec, frame):
        reply_spec = m.BY_ID[frame.msg_id]
        fields = dict(zip(reply_spec.field_names, reply_spec.unpack(frame.payload)))
        if reply_spec.name == "NACK":
            self.stats.nacks += 1
            return NackError(spec.name, fields["error"], fields["detail"], fields["state"])
        return Reply(reply_spec.name, fields)
