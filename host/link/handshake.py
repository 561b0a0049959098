"""Saying HELLO: the handshake at connect (HELLO until VERSION, the version
check, the watchdog armed, what the session had set restored), and again
after a NACK "no session", when the robot has reset since our HELLO; or,
when another host's HELLO replaced ours, giving way to it."""
from shared.protocol import messages as m

from host.link.errors import LinkError, LinkLost, LinkTimeout, ProtocolVersionError, SessionTaken

RESTORED_BY_NAME = (("SET_PARAMS", "the parameters"), ("SET_GAINS", "the gains"))

# Who answered a handshake (Handshake._identify; docs/protocol.md §6.8).
MET_FIRST = "first"          # this session's first robot
MET_SAME_BOOT = "same boot"  # the same robot, not rebooted
MET_REBOOTED = "rebooted"    # the same robot, rebooted
MET_ANOTHER = "another"      # another robot
MET_UNKNOWN = "unknown"      # a robot without GET_IDENTITY

# What resets an Uno that nobody reset, most likely first (docs/firmware.md,
# "Safety"): for the operator who sees the reset in the console.
UNEXPECTED_RESET_CAUSES = ("the supply dipped (the motors starting on a battery the Uno shares: "
                           "give the Uno its own supply), or another program opened its "
                           "serial port (DTR resets the board), or a loop pass outlasted the "
                           "64 ms watchdog (docs/firmware.md, Safety)")


def version_mismatch(robot_version):
    """What to tell the operator when the robot speaks another protocol
    version (its VERSION, or a NACK *protocol version* whose detail is it):
    which side is older, so which to update."""
    if robot_version < m.PROTOCOL_VERSION:
        update = ("the robot's firmware is older: flash this host's firmware "
                  "(alex firmware flash)")
    else:
        update = "this host is older: update the host software to the robot's release"
    return "the robot speaks protocol version %d, this host version %d; %s" % (
        robot_version, m.PROTOCOL_VERSION, update)


class Handshake:
    """Mixed into Session, which provides _send(), transport, the settings and
    the link state these methods read and set."""

    def _hello(self, timeout_s):
        """HELLO (retried) until VERSION arrives; returns it and when it was sent."""
        deadline = self.clock.monotonic() + timeout_s
        attempts = max(1, int(timeout_s / self.timeout_s))
        try:
            self.transport.write(b"\x00")  # ends any partial frame the robot holds
        except Exception as error:
            raise LinkLost("cannot write to %s: %s" % (self.url, error)) from None
        while True:
            try:
                # When it was sent, not answered: the robot took it no earlier.
                hello_sent = self.clock.monotonic()
                return self._send("HELLO", (self.session_id,), retries=attempts), hello_sent
            except LinkTimeout:
                if self.clock.monotonic() >= deadline:
                    raise LinkTimeout(
                        "no answer to HELLO from %s within %.1f s: is it an ALEX robot "
                        "running the firmware, at %d baud?" % (
                            self.url or "the port", timeout_s, self.baudrate)) from None

    def _handshake(self, timeout_s):
        """HELLO until VERSION arrives, then arm the watchdog, restore what
        this session had set (parameters, gains, telemetry rate) unless the
        robot is another one or has lost nothing. Returns who answered
        (MET_*: _identify)."""
        version, hello_sent = self._hello(timeout_s)
        robot_version = version["protocol_version"]
        if robot_version != m.PROTOCOL_VERSION:
            raise ProtocolVersionError(version_mismatch(robot_version))
        self.version = version.fields
        self.telemetry_stream.restart()
        self._robot_uptime_seen_ms = None
        self._hello_time = hello_sent
        self.taken_by_another = None
        self._connected = True
        if self.heartbeat_s:
            self._send("HEARTBEAT", (self.session_id, self.watchdog_ms))
            self._heartbeat.last_time = self.clock.monotonic()
        met = self._identify()
        if met in (MET_FIRST, MET_REBOOTED, MET_UNKNOWN):   # what we had set before a reset
            self.push_settings()
        if self.telemetry_rate_hz:
            self._send("SET_TELEMETRY", (self.telemetry_rate_hz,))
        return met

    def _identify(self):
        """GET_IDENTITY (a robot with CAP_IDENTITY) against the identity this
        session met before: MET_FIRST (none before), MET_SAME_BOOT,
        MET_REBOOTED, MET_ANOTHER, or MET_UNKNOWN (a robot that cannot say).
        Another robot becomes the one this session knows; self.other_robot
        says what it met until push_settings()."""
        if not self.version["capabilities"] & m.CAP_IDENTITY:
            self.identity = None
            return MET_UNKNOWN
        reply = self._send("GET_IDENTITY")
        now = dict(reply.fields)
        before, self.identity = self.identity, now
        if before is None:
            return MET_FIRST
        if now["robot_id"] != before["robot_id"]:
            self.other_robot = (
                "another robot answered on %s: id %08X (build 0x%08X, up %.1f s), not id %08X, "
                "the robot this console had; none of this console's gains or parameters were "
                "pushed onto it: check it is the robot you mean, then `push` sends them" % (
                    self.url or "the port", now["robot_id"], now["build_id"],
                    now["uptime_ms"] / 1000.0, before["robot_id"]))
            return MET_ANOTHER
        if now["boot_count"] != before["boot_count"]:
            return MET_REBOOTED
        return MET_SAME_BOOT

    def push_settings(self):
        """Sends the parameters and gains this session has set (what a reset
        loses); another robot met at a reconnect is then this session's."""
        for name, _ in RESTORED_BY_NAME:
            if name in self._restore:
                self._send(name, self._restore[name])
        self.other_robot = None
        return [what for name, what in RESTORED_BY_NAME if name in self._restore]

    def met_words(self, met):
        """The operator's words on who answered a reconnect."""
        if met == MET_SAME_BOOT:
            return ("the same robot (id %08X), not rebooted: its settings and odometry are as "
                    "they were" % self.identity["robot_id"])
        if met == MET_REBOOTED:
            return ("the same robot (id %08X), rebooted (boot %d): odometry restarted at 0, "
                    "this console's settings restored" % (self.identity["robot_id"],
                                                           self.identity["boot_count"]))
        if met == MET_ANOTHER:
            return self.other_robot
        return "a robot that cannot say whether it is the same one (no GET_IDENTITY)"

    def _recover_from_reset(self, name, error=m.ERR_NO_SESSION):
        """The robot NACKed `name` "no session" or "session taken". "Session
        taken" (a robot with CAP_IDENTITY, to a HEARTBEAT) says another
        host's HELLO replaced ours: give way (SessionTaken). "No session":
        either it has reset since our HELLO (say HELLO again and restore), or,
        from a robot without that NACK, another host's HELLO replaced ours."""
        if error == m.ERR_SESSION_TAKEN or not self._robot_rebooted():
            self._taken(name)       # raises SessionTaken
        self.stats.resets_detected += 1
        try:
            met = self._handshake(self.connect_timeout_s)
        except LinkError as error:
            self._lost("no answer to HELLO after a reset")
            raise LinkLost("the robot reset (it NACKed %s: no session) and the new HELLO "
                           "failed: %s" % (name, error)) from None
        if met == MET_ANOTHER:
            self._event("the robot NACKed %s: no session, and %s" % (name, self.other_robot))
            return
        restored = ["the heartbeat watchdog (%d ms)" % self.watchdog_ms] if self.heartbeat_s \
            else []
        restored += [what for n, what in RESTORED_BY_NAME if n in self._restore]
        if self.telemetry_rate_hz:
            restored.append("telemetry at %d Hz" % self.telemetry_rate_hz)
        self._event("the robot reset (it NACKed %s: no session); said HELLO again%s; "
                    "odometry restarted at 0. If nobody reset it: %s" % (
                        name, ", restored " + ", ".join(restored) if restored else "",
                        UNEXPECTED_RESET_CAUSES))

    def _robot_rebooted(self):
        """After a NACK "no session": did the robot reboot since our HELLO, or
        has it been up all along, so that another host's HELLO replaced our
        session? Its uptime tells, by two clocks:
          - the robot's own: an uptime below one it reported since our HELLO
            (STATUS, telemetry) went back, so the board restarted. This holds
            whatever the host's clock did (a laptop suspended, a simulation
            running faster than the wall);
          - the host's: a board that rebooted after our HELLO has been up for
            less time than has passed since we sent it (1 ms is allowed for
            the robot's whole-ms clock).
        When STATUS cannot be had, it is taken for a reboot (the recovery then
        says HELLO)."""
        if self._hello_time is None:
            return True
        try:
            status = self._send("GET_STATUS", retries=1)
        except LinkError:
            return True
        uptime_ms = status["uptime_ms"]
        for seen_ms in (self._robot_uptime_seen_ms, self.telemetry_stream.robot_time_ms):
            if seen_ms is not None and uptime_ms < seen_ms:
                return True
        since_hello_ms = (self.clock.monotonic() - self._hello_time) * 1000.0
        return uptime_ms <= since_hello_ms + 1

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
