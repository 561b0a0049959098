"""Session: the host's end of the link, over anything pyserial opens.

    with Session("/dev/ttyACM0") as robot:      # or a pty path, socket://, loop peer
        robot.move(200, 150)                     # ACKed, or NackError / LinkTimeout
        for sample in robot.telemetry(rate_hz=20, timeout_s=2):
            print(sample["left_ticks"])

It is made of one part per concept: the transport (the port, reopening it,
framing: transport.py), the command channel (seq, retries, reply matching:
channel.py), the heartbeat (heartbeat.py), the telemetry stream
(telemetry.py) and the robot's commands by name (robot_api.py). Session
owns the life cycle of the link: connect, the HELLO handshake, reconnect,
and recovery after a board reset.

What it does for a flaky USB cable:
  * connect waits out the Uno's reset-on-open boot, then HELLOs (retried)
    and refuses a protocol version mismatch with a clear message;
  * one command in flight at a time, matched by sequence number and command
    id; a timeout retransmits the same bytes (same seq, so the robot re-ACKs
    and does not execute twice), at most `retries` times; a NACK for a bad
    CRC or length retransmits at once;
  * every command frame starts with 0x00, so whatever noise preceded it ends
    there and the command itself is never merged with it;
  * a heartbeat thread sends HEARTBEAT every heartbeat_s, busy or not, so
    the robot's watchdog stays armed and a board reset is noticed within
    one period even while commands flow;
  * a reset board NACKs motion, SET_* and HEARTBEAT "no session" until it
    hears a HELLO, so a reset is also noticed at the very next such command:
    the session then HELLOs again, re-arms the watchdog, restores the
    parameters, gains and telemetry rate it had set, reports it to on_event
    (and in stats.resets_detected), and sends the command again, once;
    a vanished port is reopened until it comes back;
  * telemetry goes to a callback and to a bounded queue read by
    telemetry(); gaps in its sequence numbers count as lost frames;
  * close() sends STOP.
"""
import collections
import random
import threading
import time

from shared.protocol import messages as m

from host.link.channel import Reply, command_spec  # noqa: F401  Reply: re-exported
from host.link.channel import CommandChannel
from host.link.errors import (  # noqa: F401  re-exported: the link's errors
    LinkError, LinkLost, LinkTimeout, NackError, OutOfRange, ProtocolVersionError, SessionTaken)
from host.link.gains import GAIN_NAMES, gains_from_wire, gains_to_wire  # noqa: F401
from host.link.heartbeat import Heartbeat
from host.link.robot_api import RobotApi
from host.link.stats import LinkStats
from host.link.telemetry import TelemetryStream
from host.link.transport import Transport, default_boot_wait_s  # noqa: F401

STOP_ID = m.BY_NAME["STOP"].msg_id
RESTORED_BY_NAME = (("SET_PARAMS", "the parameters"), ("SET_GAINS", "the gains"))


class Session(RobotApi):
    def __init__(self, url=None, *, port=None, baudrate=115200, timeout_s=0.25, retries=3,
                 connect_timeout_s=5.0, boot_wait_s=None, heartbeat_s=0.5,
                 watchdog_ms=1500, on_telemetry=None, auto_reconnect=True,
                 reconnect_timeout_s=10.0, telemetry_queue=2000, session_id=None,
                 on_event=None):
        if url is None and port is None:
            raise LinkError("Session needs a port: a device (/dev/ttyACM0, COM3), "
                            "a pty path, or a pyserial URL")
        self.url = url
        self.timeout_s = timeout_s
        self.retries = retries
        self.connect_timeout_s = connect_timeout_s
        self.heartbeat_s = heartbeat_s
        self.watchdog_ms = watchdog_ms
        # on_event(text): what the session did by itself that an operator
        # should know (a board reset it recovered from, an unconfirmed STOP).
        self.on_event = on_event
        self.events = collections.deque(maxlen=100)
        self.auto_reconnect = auto_reconnect and port is None
        self.reconnect_timeout_s = reconnect_timeout_s
        self.session_id = session_id or random.randrange(1, 0x10000)
        self.stats = LinkStats()
        self.transport = Transport(url, port, baudrate, boot_wait_s, self._on_frame, self._lost)
        self.channel = CommandChannel(self.transport, self.stats, self._lost)
        self.telemetry_stream = TelemetryStream(self.stats, telemetry_queue, on_telemetry)
        self._heartbeat = Heartbeat(self)
        self.version = None
        self.telemetry_rate_hz = 0
        self.loss_reason = None
        self.taken_by_another = None   # why, once another host's HELLO replaced ours
        self._restore = {}        # what this session has set on the robot (restored after a reset)
        self._lock = threading.RLock()
        self._connected = False
        self._closing = False
        self._lost_at = None      # when the link went down (None while up)
        self._hello_time = None   # when our last accepted HELLO was sent (monotonic)

    # -- the parts, as the session's old attributes ------------------------
    @property
    def baudrate(self):
        return self.transport.baudrate

    @property
    def boot_wait_s(self):
        return self.transport.boot_wait_s

    @property
    def decoder(self):
        return self.transport.decoder

    @property
    def _port(self):
        return self.transport.port

    @property
    def on_telemetry(self):
        return self.telemetry_stream.on_sample

    @on_telemetry.setter
    def on_telemetry(self, callback):
        self.telemetry_stream.on_sample = callback

    @property
    def connected(self):
        return self._connected

    # -- life cycle -----------------------------------------------------
    def open(self):
        with self._lock:
            self._closing = False
            self._lost_at = None
            self.transport.open()
            try:
                self._handshake(self.connect_timeout_s)
            except Exception:
                self._close_port()
                raise
            self.telemetry_stream.start_dispatcher(lambda: self._closing)
            self._heartbeat.start()
        return self

    def close(self):
        """Stops the motors (best effort), then the threads and the port.
        Returns True if STOP was confirmed (or there was nothing to stop)."""
        if self._closing:
            return True
        confirmed = True
        try:
            # A session another host took over leaves the robot to that host:
            # a STOP now would stop the other operator's motion.
            if self._connected and self.taken_by_another is None:
                self.request("STOP", retries=1, timeout_s=min(self.timeout_s, 0.25))
        except LinkError as error:
            confirmed = False
            self._event("STOP on close was not confirmed (%s): the robot may still be "
                        "moving until its watchdog stops it" % error)
        self._closing = True
        self._heartbeat.join()
        self.telemetry_stream.join_dispatcher()
        with self._lock:
            self._close_port()
        return confirmed

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()
        return False

    def _close_port(self):
        self._connected = False
        self.transport.close()

    def _event(self, text):
        self.events.append(text)
        callback = self.on_event
        if callback is not None:
            try:
                callback(text)
            except Exception:
                pass

    def _on_frame(self, frame):
        """The reader thread's frames: replies to the channel, telemetry to its stream."""
        if frame.kind == m.REPLY:
            self.channel.on_reply(frame)
        elif frame.kind == m.TELEMETRY:
            self.telemetry_stream.on_frame(frame)

    # -- the handshake --------------------------------------------------
    def _hello(self, timeout_s):
        """HELLO (retried) until VERSION arrives; returns it and when it was sent."""
        deadline = time.monotonic() + timeout_s
        attempts = max(1, int(timeout_s / self.timeout_s))
        try:
            self.transport.write(b"\x00")  # ends any partial frame the robot holds
        except Exception as error:
            raise LinkLost("cannot write to %s: %s" % (self.url, error)) from None
        while True:
            try:
                # When it was sent, not answered: the robot took it no earlier.
                hello_sent = time.monotonic()
                return self._send("HELLO", (self.session_id,), retries=attempts), hello_sent
            except LinkTimeout:
                if time.monotonic() >= deadline:
                    raise LinkTimeout(
                        "no answer to HELLO from %s within %.1f s: is it an ALEX robot "
                        "running the firmware, at %d baud?" % (
                            self.url or "the port", timeout_s, self.baudrate)) from None

    def _handshake(self, timeout_s):
        """HELLO until VERSION arrives, then arm the watchdog, restore what
        this session had set (parameters, gains, telemetry rate)."""
        version, hello_sent = self._hello(timeout_s)
        robot_version = version["protocol_version"]
        if robot_version != m.PROTOCOL_VERSION:
            raise ProtocolVersionError(
                "the robot speaks protocol version %d, this host speaks version %d: "
                "flash the matching firmware or update the host software" % (
                    robot_version, m.PROTOCOL_VERSION))
        self.version = version.fields
        self.telemetry_stream.restart()
        self._hello_time = hello_sent
        self.taken_by_another = None
        self._connected = True
        if self.heartbeat_s:
            self._send("HEARTBEAT", (self.session_id, self.watchdog_ms))
            self._heartbeat.last_time = time.monotonic()
        for name, _ in RESTORED_BY_NAME:  # what we had set before a reset
            if name in self._restore:
                self._send(name, self._restore[name])
        if self.telemetry_rate_hz:
            self._send("SET_TELEMETRY", (self.telemetry_rate_hz,))

    # -- commands -------------------------------------------------------
    def request(self, name, values=(), validate=True, retries=None, timeout_s=None,
                recover=True):
        """Sends one command and returns its Reply; raises NackError, LinkTimeout.
        A NACK "no session" (the board reset) makes it HELLO again, restore
        what this session had set, and send the command once more; with
        recover=False that NACK is raised instead."""
        spec, values = command_spec(name, values, validate)
        if self.taken_by_another is not None and name != "STOP":
            raise SessionTaken(self.taken_by_another)
        self._fail_fast()
        with self._lock:
            self._ensure_connected()
            recovery = self._recover_from_reset if recover else None
            reply = self.channel.request(spec, values, self._retries(retries),
                                         self._timeout(timeout_s), recovery)
            self._remember(name, values)
        return reply

    def _send(self, name, values=(), retries=None, timeout_s=None):
        """A command on the link as it stands, without request()'s checks and
        recovery: the handshake's own commands."""
        spec, values = command_spec(name, values)
        with self._lock:
            reply = self.channel.exchange(spec, values, self._retries(retries),
                                          self._timeout(timeout_s))
            self._remember(name, values)
        return reply

    def _retries(self, retries):
        return self.retries if retries is None else retries

    def _timeout(self, timeout_s):
        return self.timeout_s if timeout_s is None else timeout_s

    def _remember(self, name, values):
        if name in ("SET_GAINS", "SET_PARAMS"):
            self._restore[name] = values

    # -- after a NACK "no session" ------------------------------------------
    def _recover_from_reset(self, name):
        """The robot NACKed `name` "no session". Either it has reset since our
        HELLO (say HELLO again and restore), or another host's HELLO replaced
        ours (give way: SessionTaken)."""
        if not self._robot_rebooted():
            self._taken(name)       # raises SessionTaken
        self.stats.resets_detected += 1
        try:
            self._handshake(self.connect_timeout_s)
        except LinkError as error:
            self._lost("no answer to HELLO after a reset")
            raise LinkLost("the robot reset (it NACKed %s: no session) and the new HELLO "
                           "failed: %s" % (name, error)) from None
        restored = ["the heartbeat watchdog (%d ms)" % self.watchdog_ms] if self.heartbeat_s \
            else []
        restored += [what for n, what in RESTORED_BY_NAME if n in self._restore]
        if self.telemetry_rate_hz:
            restored.append("telemetry at %d Hz" % self.telemetry_rate_hz)
        self._event("the robot reset (it NACKed %s: no session); said HELLO again%s; "
                    "odometry restarted at 0" % (
                        name, ", restored " + ", ".join(restored) if restored else ""))

    def _robot_rebooted(self):
        """After a NACK "no session": did the robot reboot since our HELLO, or
        has it been up all along, so that another host's HELLO replaced our
        session? Its uptime tells: a board that rebooted after our HELLO has
        been up for less time than has passed since we sent it (1 ms is
        allowed for the robot's whole-ms clock). When STATUS cannot be had, it
        is taken for a reboot (the recovery then says HELLO)."""
        if self._hello_time is None:
            return True
        try:
            status = self._send("GET_STATUS", retries=1)
        except LinkError:
            return True
        since_hello_ms = (time.monotonic() - self._hello_time) * 1000.0
        return status["uptime_ms"] <= since_hello_ms + 1

    def _taken(self, name):
        """Another host's HELLO replaced ours. Saying HELLO back would take the
        robot from that host, which would take it back: two hosts stealing the
        session from each other forever. So this session gives way: it sends
        nothing more (no heartbeat, and no STOP on close) except a STOP the
        operator asks for, and every other command fails with SessionTaken."""
        self.stats.sessions_taken += 1
        self.taken_by_another = (
            "another host said HELLO to the robot (it NACKed %s: no session, and it has not "
            "rebooted), so this console no longer controls it; the robot's watchdog now "
            "follows the other host: close the other console and reconnect this one to take "
            "it back" % name)
        self._event(self.taken_by_another)
        raise SessionTaken(self.taken_by_another)

    # -- a link that went down ------------------------------------------------
    def _fail_fast(self):
        """Raises LinkLost at once if the link has been down longer than one
        reconnect window: a command then fails in no time instead of waiting
        out another window (the heartbeat thread keeps trying meanwhile)."""
        if self._connected or self._closing or not self.auto_reconnect:
            return
        lost_at = self._lost_at
        if lost_at is not None and time.monotonic() - lost_at > self.reconnect_timeout_s:
            raise LinkLost("lost the robot on %s %.0f s ago (%s) and could not reconnect; "
                           "still trying in the background: check the cable and the power" % (
                               self.url, time.monotonic() - lost_at, self.loss_reason))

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
        remaining = self.reconnect_timeout_s - (time.monotonic() - self._lost_at)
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
        deadline = time.monotonic() + timeout_s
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
            if time.monotonic() >= deadline:
                break
            time.sleep(0.2)
        raise LinkLost("lost the robot on %s and could not reconnect within %.0f s (%s)" % (
            self.url, timeout_s, last_error))

    def _reopen(self, deadline):
        self._connected = False
        self.transport.reopen()
        self._handshake(min(self.connect_timeout_s, max(0.5, deadline - time.monotonic())))
        self.stats.reconnects += 1
        if self._lost_at is not None:
            self._event("link back: reconnected to %s after %.1f s" % (
                self.url, time.monotonic() - self._lost_at))
        self._lost_at = None

    def _lost(self, why):
        self._connected = False
        if self._lost_at is None and not self._closing:
            self.loss_reason = why
            self._lost_at = time.monotonic()
            if self.auto_reconnect:
                self._event("link lost (%s), reconnecting for up to %.0f s..." % (
                    why, self.reconnect_timeout_s))
            else:
                self._event("link lost (%s)" % why)

    # -- telemetry ----------------------------------------------------------
    def telemetry(self, timeout_s=1.0, rate_hz=None):
        """Yields telemetry samples (dicts) until none arrives for timeout_s."""
        if rate_hz is not None:
            self.set_telemetry(rate_hz)
        yield from self.telemetry_stream.samples(timeout_s)

    def drain_telemetry(self):
        return self.telemetry_stream.drain()

    def link_stats(self):
        return self.stats.as_dict(self.decoder)
