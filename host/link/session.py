"""Session: the host's end of the link, over anything pyserial opens.

    with Session("/dev/ttyACM0") as robot:      # or a pty path, socket://, loop peer
        robot.move(200, 150)                     # ACKed, or NackError / LinkTimeout
        for sample in robot.telemetry(rate_hz=20, timeout_s=2):
            print(sample["left_ticks"])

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
import math
import os
import queue
import random
import threading
import time

from shared.errors import AlexError
from shared.fixed import ONE_Q16
from shared.protocol import frame as framing
from shared.protocol import messages as m

STOP_ID = m.BY_NAME["STOP"].msg_id
RETRANSMIT_AT_ONCE = (m.ERR_BAD_CRC, m.ERR_BAD_LENGTH)


class LinkError(AlexError):
    """Something about the link to the robot; the message says what to do."""


class LinkTimeout(LinkError):
    pass


class LinkLost(LinkError):
    pass


class ProtocolVersionError(LinkError):
    pass


class SessionTaken(LinkError):
    """Another host said HELLO to the robot, which replaced this session."""


class OutOfRange(LinkError):
    """A command value outside the table's range; nothing was sent."""


class NackError(LinkError):
    def __init__(self, command, error, detail, state):
        self.command = command
        self.error = error
        self.error_name = m.ERROR_NAMES.get(error, "error %d" % error)
        self.detail = detail
        self.state = state
        spec = m.BY_NAME.get(command)
        where = ""
        if error == m.ERR_OUT_OF_RANGE and spec and detail < len(spec.fields):
            field = spec.fields[detail]
            where = " (%s must be %d..%d)" % (field[0], field[2], field[3])
        state_name = m.STATE_NAMES.get(state, str(state))
        hint = {
            m.ERR_DISCONNECTED: "; the autopilot disconnected: send CLEAR first",
            m.ERR_BUSY: "; a motion is running: wait for it or send STOP",
            m.ERR_NOT_ALLOWED: "; stop the motion first",
            m.ERR_NO_SESSION: "; the robot has had no HELLO since it booted (it reset): "
                              "reconnect",
        }.get(error, "")
        super().__init__("%s NACKed: %s%s [robot %s]%s" % (
            command, self.error_name, where, state_name, hint))


class Reply:
    def __init__(self, name, fields):
        self.name = name
        self.fields = fields

    def __getitem__(self, key):
        return self.fields[key]

    def __repr__(self):
        return "Reply(%s, %r)" % (self.name, self.fields)


class LinkStats:
    FIELDS = ("sent", "retries", "timeouts", "replies", "nacks", "unmatched",
              "telemetry", "lost_telemetry", "duplicate_telemetry", "dropped_telemetry",
              "callback_errors", "reconnects", "resets_detected", "sessions_taken")

    def __init__(self):
        for name in self.FIELDS:
            setattr(self, name, 0)

    def as_dict(self, decoder=None):
        result = dict((name, getattr(self, name)) for name in self.FIELDS)
        if decoder is not None:
            counts = decoder.stats()
            result["crc_errors"] = counts["crc"]
            result["resyncs"] = counts["rejects"]
            result["frames_in"] = counts["frames"]
            result["bytes_in"] = counts["bytes"]
            result["decoder"] = counts
        return result


def default_boot_wait_s(url):
    """An Uno resets when its port opens and sits in the bootloader ~1-2 s.
    A pty or a URL has no such boot."""
    if not isinstance(url, str) or "://" in url:
        return 0.0
    if os.path.realpath(url).startswith("/dev/pts/"):
        return 0.0
    return 2.0


class Session:
    def __init__(self, url=None, *, port=None, baudrate=115200, timeout_s=0.25, retries=3,
                 connect_timeout_s=5.0, boot_wait_s=None, heartbeat_s=0.5,
                 watchdog_ms=1500, on_telemetry=None, auto_reconnect=True,
                 reconnect_timeout_s=10.0, telemetry_queue=2000, session_id=None,
                 on_event=None):
        if url is None and port is None:
            raise LinkError("Session needs a port: a device (/dev/ttyACM0, COM3), "
                            "a pty path, or a pyserial URL")
        self.url = url
        self._port = port
        self._owns_port = port is None
        self.baudrate = baudrate
        self.timeout_s = timeout_s
        self.retries = retries
        self.connect_timeout_s = connect_timeout_s
        self.boot_wait_s = default_boot_wait_s(url) if boot_wait_s is None else boot_wait_s
        self.heartbeat_s = heartbeat_s
        self.watchdog_ms = watchdog_ms
        self.on_telemetry = on_telemetry
        # on_event(text): what the session did by itself that an operator
        # should know (a board reset it recovered from, an unconfirmed STOP).
        self.on_event = on_event
        self.events = collections.deque(maxlen=100)
        # What this session has set on the robot (restored after a reset).
        self._restore = {}
        self._last_heartbeat_time = 0.0
        self._lost_at = None  # when the link went down (None while up)
        self.auto_reconnect = auto_reconnect and self._owns_port
        self.reconnect_timeout_s = reconnect_timeout_s
        self.session_id = session_id or random.randrange(1, 0x10000)
        self.stats = LinkStats()
        self.decoder = framing.FrameDecoder()
        self.version = None
        self.telemetry_rate_hz = 0
        self._queue = collections.deque(maxlen=telemetry_queue)
        # The callback runs on its own thread, so a slow one never delays replies.
        self._callback_queue = queue.Queue(maxsize=telemetry_queue)
        self._dispatcher = None
        self.loss_reason = None
        self._queue_cond = threading.Condition()
        self._lock = threading.RLock()
        self._pending = None  # [seq, command spec, event, reply frame]
        self._pending_lock = threading.Lock()
        self._seq = random.randrange(256)
        self._last_telemetry_seq = None
        self._last_command_time = 0.0
        self._connected = False
        self._closing = False
        self._hello_time = None   # when our last accepted HELLO was sent (monotonic)
        self.taken_by_another = None   # why, once another host's HELLO replaced ours
        self._reader = None
        self._heartbeat = None
        self._port_generation = 0

    # -- life cycle -----------------------------------------------------
    def open(self):
        with self._lock:
            self._closing = False
            self._lost_at = None
            self._open_port()
            try:
                self._handshake(self.connect_timeout_s)
            except Exception:
                self._close_port()
                raise
            if self.on_telemetry is not None and not self._dispatcher:
                self._dispatcher = threading.Thread(target=self._dispatch_loop,
                                                    name="alex-telemetry", daemon=True)
                self._dispatcher.start()
            if self.heartbeat_s and not self._heartbeat:
                self._heartbeat = threading.Thread(target=self._heartbeat_loop,
                                                   name="alex-heartbeat", daemon=True)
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
        heartbeat = self._heartbeat
        if heartbeat and heartbeat is not threading.current_thread():
            heartbeat.join(timeout=2)
        self._heartbeat = None
        dispatcher = self._dispatcher
        if dispatcher:
            dispatcher.join(timeout=2)
        self._dispatcher = None
        with self._lock:
            self._close_port()
        return confirmed

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()
        return False

    @property
    def connected(self):
        return self._connected

    def _open_port(self):
        if self._owns_port:
            import serial
            import host.link.loop_peer  # noqa: F401  registers alexpeer://
            try:
                self._port = serial.serial_for_url(self.url, baudrate=self.baudrate,
                                                   timeout=0.02, write_timeout=2)
            except (serial.SerialException, OSError, ValueError) as error:
                raise LinkLost("cannot open %s: %s (is the robot plugged in, and the "
                               "port name right?)" % (self.url, error)) from None
            if self.boot_wait_s:
                time.sleep(self.boot_wait_s)
        try:
            self._port.reset_input_buffer()
        except Exception:
            pass
        self.decoder.reset()
        self._port_generation += 1
        self._reader = threading.Thread(target=self._read_loop, args=(self._port_generation,),
                                        name="alex-reader", daemon=True)
        self._port_alive = True
        self._reader.start()

    def _event(self, text):
        self.events.append(text)
        callback = self.on_event
        if callback is not None:
            try:
                callback(text)
            except Exception:
                pass

    def _close_port(self):
        self._connected = False
        self._port_generation += 1
        port = self._port
        if port is not None:
            try:
                port.cancel_read()
            except Exception:
                pass
        reader = self._reader
        if reader and reader is not threading.current_thread():
            reader.join(timeout=1)
        self._reader = None
        if port is not None and self._owns_port:
            try:
                port.close()
            except Exception:
                pass
            self._port = None

    def _handshake(self, timeout_s):
        """HELLO until VERSION arrives, then arm the watchdog, restore telemetry."""
        deadline = time.monotonic() + timeout_s
        attempts = max(1, int(timeout_s / self.timeout_s))
        try:
            self._port.write(b"\x00")  # ends any partial frame the robot holds
        except Exception as error:
            raise LinkLost("cannot write to %s: %s" % (self.url, error)) from None
        version = None
        while version is None:
            try:
                # When it was sent, not answered: the robot took it no earlier.
                hello_sent = time.monotonic()
                version = self.request("HELLO", (self.session_id,), retries=attempts,
                                       _handshake=True)
            except LinkTimeout:
                if time.monotonic() >= deadline:
                    raise LinkTimeout(
                        "no answer to HELLO from %s within %.1f s: is it an ALEX robot "
                        "running the firmware, at %d baud?" % (
                            self.url or "the port", timeout_s, self.baudrate)) from None
        robot_version = version["protocol_version"]
        if robot_version != m.PROTOCOL_VERSION:
            raise ProtocolVersionError(
                "the robot speaks protocol version %d, this host speaks version %d: "
                "flash the matching firmware or update the host software" % (
                    robot_version, m.PROTOCOL_VERSION))
        self.version = version.fields
        self._last_telemetry_seq = None
        self._hello_time = hello_sent
        self.taken_by_another = None
        self._connected = True
        if self.heartbeat_s:
            self.request("HEARTBEAT", (self.session_id, self.watchdog_ms), _handshake=True)
            self._last_heartbeat_time = time.monotonic()
        for name in ("SET_PARAMS", "SET_GAINS"):  # what we had set before a reset
            if name in self._restore:
                self.request(name, self._restore[name], _handshake=True)
        if self.telemetry_rate_hz:
            self.request("SET_TELEMETRY", (self.telemetry_rate_hz,), _handshake=True)

    # -- commands -------------------------------------------------------
    def request(self, name, values=(), validate=True, retries=None, timeout_s=None,
                _handshake=False, _after_reset=False):
        """Sends one command and returns its Reply; raises NackError, LinkTimeout.
        A NACK "no session" (the board reset) makes it HELLO again, restore
        what this session had set, and send the command once more."""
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
                    name, field[0], field[2], field[3], value))
        if validate:
            bad = spec.out_of_range(values)
            if bad >= 0:
                field = spec.fields[bad]
                raise OutOfRange("%s: %s=%s is out of range %d..%d" % (
                    name, field[0], values[bad], field[2], field[3]))
        retries = self.retries if retries is None else retries
        timeout_s = self.timeout_s if timeout_s is None else timeout_s
        if self.taken_by_another is not None and not _handshake and name != "STOP":
            raise SessionTaken(self.taken_by_another)
        if not _handshake:
            self._fail_fast()
        with self._lock:
            if not _handshake:
                self._ensure_connected()
            self._seq = (self._seq + 1) & 0xFF
            seq = self._seq
            wire = b"\x00" + framing.encode_frame(m.COMMAND, seq, spec.msg_id, spec.pack(values))
            attempt = 0
            while True:
                event = threading.Event()
                pending = [seq, spec, event, None]
                with self._pending_lock:
                    self._pending = pending
                try:
                    self._port.write(wire)
                except Exception as error:
                    self._lost("write failed: %s" % error)
                    raise LinkLost("lost the port %s while sending %s: %s" % (
                        self.url, name, error)) from None
                self.stats.sent += 1
                if attempt:
                    self.stats.retries += 1
                self._last_command_time = time.monotonic()
                got = event.wait(timeout_s)
                with self._pending_lock:
                    self._pending = None
                reply = pending[3]
                if got and reply is not None:
                    result = self._interpret(spec, reply)
                    if isinstance(result, NackError):
                        if result.error in RETRANSMIT_AT_ONCE and attempt < retries:
                            attempt += 1
                            continue
                        if (result.error == m.ERR_NO_SESSION and not _handshake
                                and not _after_reset):
                            if not self._robot_rebooted():
                                self._taken(name)       # raises SessionTaken
                            self._recover_from_reset(name)
                            return self.request(name, values, validate, retries, timeout_s,
                                                _after_reset=True)
                        raise result
                    if name in ("SET_GAINS", "SET_PARAMS"):
                        self._restore[name] = values
                    return result
                attempt += 1
                if attempt > retries:
                    self.stats.timeouts += 1
                    raise LinkTimeout(
                        "no reply to %s after %d attempts of %.2f s: check the cable and "
                        "that the robot is powered" % (name, attempt, timeout_s))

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
            status = self.request("GET_STATUS", retries=1, _handshake=True)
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

    def _recover_from_reset(self, name):
        """The robot NACKed `name` "no session": it has reset since our HELLO."""
        self.stats.resets_detected += 1
        try:
            self._handshake(self.connect_timeout_s)
        except LinkError as error:
            self._lost("no answer to HELLO after a reset")
            raise LinkLost("the robot reset (it NACKed %s: no session) and the new HELLO "
                           "failed: %s" % (name, error)) from None
        restored = ["the heartbeat watchdog (%d ms)" % self.watchdog_ms] if self.heartbeat_s \
            else []
        restored += [{"SET_PARAMS": "the parameters", "SET_GAINS": "the gains"}[n]
                     for n in ("SET_PARAMS", "SET_GAINS") if n in self._restore]
        if self.telemetry_rate_hz:
            restored.append("telemetry at %d Hz" % self.telemetry_rate_hz)
        self._event("the robot reset (it NACKed %s: no session); said HELLO again%s; "
                    "odometry restarted at 0" % (
                        name, ", restored " + ", ".join(restored) if restored else ""))

    def _interpret(self, spec, frame):
        reply_spec = m.BY_ID[frame.msg_id]
        values = reply_spec.unpack(frame.payload)
        fields = dict(zip(reply_spec.field_names, values))
        if reply_spec.name == "NACK":
            self.stats.nacks += 1
            return NackError(spec.name, fields["error"], fields["detail"], fields["state"])
        return Reply(reply_spec.name, fields)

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
                self._close_port()
                try:
                    self._open_port()
                    self._handshake(min(self.connect_timeout_s,
                                        max(0.5, deadline - time.monotonic())))
                    self.stats.reconnects += 1
                    if self._lost_at is not None:
                        self._event("link back: reconnected to %s after %.1f s" % (
                            self.url, time.monotonic() - self._lost_at))
                    self._lost_at = None
                    return
                except LinkError as error:
                    last_error = error
            if time.monotonic() >= deadline:
                break
            time.sleep(0.2)
        raise LinkLost("lost the robot on %s and could not reconnect within %.0f s (%s)" % (
            self.url, timeout_s, last_error))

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

    # -- the reader thread ------------------------------------------------
    def _read_loop(self, generation):
        port = self._port
        while generation == self._port_generation:
            try:
                waiting = port.in_waiting
                data = port.read(waiting if waiting > 0 else 1)
            except Exception:
                if generation == self._port_generation:
                    self._lost("read failed")
                return
            if not data:
                continue
            for frame in self.decoder.feed(data):
                if frame.kind == m.REPLY:
                    self._on_reply(frame)
                elif frame.kind == m.TELEMETRY:
                    self._on_telemetry(frame)

    def _on_reply(self, frame):
        with self._pending_lock:
            pending = self._pending
            if pending is None or pending[0] != frame.seq or pending[3] is not None:
                self.stats.unmatched += 1
                return
            spec = pending[1]
            name = m.BY_ID[frame.msg_id].name
            if name in ("ACK", "NACK"):
                if frame.payload[0] != spec.msg_id:
                    self.stats.unmatched += 1
                    return
            elif name != spec.reply:
                self.stats.unmatched += 1
                return
            self.stats.replies += 1
            pending[3] = frame
            pending[2].set()

    def _on_telemetry(self, frame):
        stats = self.stats
        stats.telemetry += 1
        last = self._last_telemetry_seq
        if last is not None:
            gap = (frame.seq - last - 1) & 0xFF
            if gap == 0xFF:
                stats.duplicate_telemetry += 1
                return
            stats.lost_telemetry += gap
        self._last_telemetry_seq = frame.seq
        spec = m.BY_ID[frame.msg_id]
        sample = dict(zip(spec.field_names, spec.unpack(frame.payload)))
        sample["seq"] = frame.seq
        sample["host_time_s"] = time.time()
        if self.on_telemetry is not None:
            try:
                self._callback_queue.put_nowait(sample)
            except queue.Full:
                stats.dropped_telemetry += 1
        with self._queue_cond:
            if len(self._queue) == self._queue.maxlen:
                stats.dropped_telemetry += 1
            self._queue.append(sample)
            self._queue_cond.notify_all()

    def _dispatch_loop(self):
        left = None  # samples still to deliver once closing (telemetry may keep coming)
        while True:
            if self._closing and left is None:
                left = self._callback_queue.qsize()
            if left is not None:
                if left <= 0:
                    return
                left -= 1
            try:
                sample = self._callback_queue.get(timeout=0.05)
            except queue.Empty:
                if self._closing:
                    return
                continue
            callback = self.on_telemetry
            if callback is None:
                continue
            try:
                callback(sample)
            except Exception:
                self.stats.callback_errors += 1

    # -- the heartbeat thread ------------------------------------------------
    def _heartbeat_loop(self):
        # On a fixed period, whatever else is sent: commands feed the watchdog
        # too, but only HEARTBEAT (and motion/SET_*) tells us of a reset.
        while not self._closing:
            time.sleep(min(self.heartbeat_s, 0.05))
            if self._closing:
                return
            if time.monotonic() - self._last_heartbeat_time < self.heartbeat_s:
                continue
            if not self._connected:
                if self.auto_reconnect and not self._closing:
                    if self._lost_at is None:
                        self._lost("not connected")
                    try:
                        self._reconnect(self.reconnect_timeout_s)
                    except LinkError:
                        pass  # commands now fail fast; keep trying in the background
                continue
            if not self._lock.acquire(timeout=0.05):
                continue  # a command is in flight; try again in a moment
            try:
                if self._closing:
                    return
                if not self._connected or self.taken_by_another is not None:
                    continue
                self._last_heartbeat_time = time.monotonic()
                self.request("HEARTBEAT", (self.session_id, self.watchdog_ms))
            except NackError:
                pass
            except LinkTimeout:
                self._lost("no reply to HEARTBEAT")
            except LinkError:
                pass
            finally:
                self._lock.release()

    # -- telemetry ----------------------------------------------------------
    def set_telemetry(self, rate_hz):
        self.request("SET_TELEMETRY", (rate_hz,))
        self.telemetry_rate_hz = rate_hz

    def telemetry(self, timeout_s=1.0, rate_hz=None):
        """Yields telemetry samples (dicts) until none arrives for timeout_s."""
        if rate_hz is not None:
            self.set_telemetry(rate_hz)
        while True:
            with self._queue_cond:
                if not self._queue:
                    self._queue_cond.wait(timeout_s)
                if not self._queue:
                    return
                sample = self._queue.popleft()
            yield sample

    def drain_telemetry(self):
        with self._queue_cond:
            samples = list(self._queue)
            self._queue.clear()
        return samples

    def link_stats(self):
        return self.stats.as_dict(self.decoder)

    # -- the commands, by name ----------------------------------------------
    def ping(self):
        return self.request("PING")

    def stop(self):
        return self.request("STOP")

    def move(self, distance_mm, speed_mm_s=150):
        return self.request("MOVE", (distance_mm, speed_mm_s))

    def turn(self, angle_deg, speed_deg_s=90):
        return self.request("TURN", (angle_deg, speed_deg_s))

    def goto(self, setpoint, speed_mm_s=150):
        if isinstance(setpoint, str):
            name = setpoint.upper()
            if name not in m.SETPOINTS:
                raise OutOfRange("no setpoint %r: use one of %s" % (setpoint, " ".join(m.SETPOINTS)))
            setpoint = m.SETPOINTS.index(name)
        return self.request("GOTO_SETPOINT", (setpoint, speed_mm_s))

    def drive(self, left_pwm, right_pwm, duration_ms=0):
        return self.request("DRIVE_OPEN_LOOP", (left_pwm, right_pwm, duration_ms))

    def clear(self):
        return self.request("CLEAR")

    def status(self):
        fields = dict(self.request("GET_STATUS").fields)
        fields["state_name"] = m.STATE_NAMES.get(fields["state"], str(fields["state"]))
        fields["last_error_name"] = m.ERROR_NAMES.get(fields["last_error"], str(fields["last_error"]))
        return fields

    def gains_raw(self):
        return self.request("GET_GAINS").fields

    def gains(self):
        """Gains as floats (Q16.16 on the wire), fuzzy as a bool."""
        return gains_from_wire(self.gains_raw())

    def set_gains(self, **changes):
        """Changes some gains (floats, by name without _q16); the rest stay."""
        current = self.gains_raw()
        values = gains_to_wire(current, changes)
        self.request("SET_GAINS", values)
        return gains_from_wire(dict(zip(m.BY_NAME["SET_GAINS"].field_names, values)))

    def params(self):
        return dict(self.request("GET_PARAMS").fields)

    def set_params(self, **changes):
        spec = m.BY_NAME["SET_PARAMS"]
        current = self.params()
        unknown = [k for k in changes if k not in spec.field_names]
        if unknown:
            raise OutOfRange("unknown parameter %s: known are %s" % (
                ", ".join(unknown), ", ".join(spec.field_names)))
        current.update(changes)
        self.request("SET_PARAMS", tuple(int(current[n]) for n in spec.field_names))
        return current


GAIN_NAMES = tuple(n[:-4] if n.endswith("_q16") else n for n in m.BY_NAME["SET_GAINS"].field_names)


def gains_from_wire(fields):
    result = {}
    for name, value in fields.items():
        if name.endswith("_q16"):
            result[name[:-4]] = value / ONE_Q16
        else:
            result[name] = bool(value)
    return result


def gains_to_wire(current, changes):
    spec = m.BY_NAME["SET_GAINS"]
    values = []
    unknown = [k for k in changes if k not in GAIN_NAMES]
    if unknown:
        raise OutOfRange("unknown gain %s: known are %s" % (", ".join(unknown), ", ".join(GAIN_NAMES)))
    for wire_name, name in zip(spec.field_names, GAIN_NAMES):
        if name in changes:
            value = changes[name]
            if wire_name.endswith("_q16"):
                try:
                    value = float(value)
                except (TypeError, ValueError):
                    raise OutOfRange("gain %s must be a number, got %r" % (name, value)) from None
                if not math.isfinite(value) or abs(value) * ONE_Q16 > 2 ** 40:
                    raise OutOfRange("gain %s must be a finite number in %g..%g, got %r" % (
                        name, 0, m.Q16_MAX_GAIN / ONE_Q16, value))
                value = int(round(value * ONE_Q16))
            else:
                value = 1 if value in (True, 1, "1", "on", "true", "yes") else 0
        else:
            value = current[wire_name]
        values.append(value)
    bad = spec.out_of_range(values)
    if bad >= 0:
        field = spec.fields[bad]
        raise OutOfRange("gain %s out of range %g..%g" % (
            GAIN_NAMES[bad], field[2] / ONE_Q16, field[3] / ONE_Q16))
    return tuple(values)
