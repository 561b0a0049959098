"""Session: the host's end of the link, over anything pyserial opens.

    with Session("/dev/ttyACM0") as robot:      # or a pty path, socket://, loop peer
        robot.move(200, 150)                     # ACKed, or NackError / LinkTimeout
        for sample in robot.telemetry(rate_hz=20, timeout_s=2):
            print(sample["left_ticks"])

It is made of one part per concept: the transport (the port, reopening it,
framing: transport.py), the command channel (seq, retries, reply matching:
channel.py), the heartbeat (heartbeat.py), the telemetry stream
(telemetry.py), the HELLO handshake and the recovery after a board reset
(handshake.py), reconnecting a link that went down (reconnect.py) and the
robot's commands by name (robot_api.py). Session puts them together: open,
close, and request(), the one way a command goes out.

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

from shared.protocol import messages as m

from host.link.channel import Reply, command_spec  # noqa: F401  Reply: re-exported
from host.link.channel import CommandChannel
from host.link.clock import WALL_CLOCK
from host.link.errors import (  # noqa: F401  re-exported: the link's errors
    LinkError, LinkLost, LinkTimeout, NackError, OutOfRange, ProtocolVersionError, SessionTaken)
from host.link.gains import GAIN_NAMES, gains_from_wire, gains_to_wire  # noqa: F401
from host.link.handshake import Handshake
from host.link.heartbeat import Heartbeat
from host.link.reconnect import Reconnect
from host.link.robot_api import RobotApi
from host.link.stats import LinkStats
from host.link.telemetry import TelemetryStream
from host.link.transport import Transport, default_boot_wait_s  # noqa: F401

STOP_ID = m.BY_NAME["STOP"].msg_id
# The host's side of the link watchdog (docs/protocol.md 6.4): the robot stops
# a motion WATCHDOG_MS after the last valid command frame, so a host that
# vanishes has its robot stopped within 250 ms. A HEARTBEAT goes out every
# HEARTBEAT_PERIOD_S, so one can arrive up to 170 ms late, or one be lost
# outright and the next 90 ms late, before the robot stops falsely; on a Pi,
# a Python thread's wake-up and USB CDC's 1 ms frames are a few ms (the
# margin is for a loaded host: docs/firmware.md, Safety). 2.5 % of the line.
WATCHDOG_MS = m.WATCHDOG_DEFAULT_MS
HEARTBEAT_PERIOD_S = m.HEARTBEAT_PERIOD_MS / 1000.0


class Session(Handshake, Reconnect, RobotApi):
    def __init__(self, url=None, *, port=None, baudrate=115200, timeout_s=0.25, retries=3,
                 connect_timeout_s=5.0, boot_wait_s=None,
                 heartbeat_s=HEARTBEAT_PERIOD_S, watchdog_ms=WATCHDOG_MS, on_telemetry=None, auto_reconnect=True,
                 reconnect_timeout_s=10.0, telemetry_queue=2000, session_id=None,
                 on_event=None, clock=WALL_CLOCK):
        if url is None and port is None:
            raise LinkError("Session needs a port: a device (/dev/ttyACM0, COM3), "
                            "a pty path, or a pyserial URL")
        self.url = url
        self.clock = clock        # every part's monotonic() and sleep() (host/link/clock.py)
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
        self.transport = Transport(url, port, baudrate, boot_wait_s, self._on_frame, self._lost,
                                   clock)
        self.channel = CommandChannel(self.transport, self.stats, self._lost)
        self.telemetry_stream = TelemetryStream(self.stats, telemetry_queue, on_telemetry)
        self._heartbeat = Heartbeat(self)
        self.version = None
        self.telemetry_rate_hz = 0
        self.loss_reason = None
        self.taken_by_another = None   # why, once another host's HELLO replaced ours
        self._restore = {}        # what this session has set on the robot (restored after a reset)
        self.identity = None      # the robot's IDENTITY at the last handshake (CAP_IDENTITY)
        self.other_robot = None   # what a reconnect met, while it is another robot than before
        self._lock = threading.RLock()
        self._connected = self._closing = False
        self._lost_at = None      # when the link went down (None while up)
        self._hello_time = None   # when our last accepted HELLO was sent (monotonic)
        self._robot_uptime_seen_ms = None  # the latest STATUS uptime since that HELLO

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

    def beat(self):
        """One HEARTBEAT now, as the heartbeat thread sends them: for a host
        on simulated time, which has no thread (host/sim/sim_port.py)."""
        if self._connected and not self._closing and self.taken_by_another is None:
            self._heartbeat.beat_now()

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
