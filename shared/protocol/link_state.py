"""The robot's side of the protocol: what each command means.

This is the reference the firmware follows, and the heart of the stand-in
peer. Bytes in (receive), bytes out; time is passed in as now_ms.

Rules (docs/protocol.md, "Semantics"):
  * every COMMAND frame gets exactly one REPLY with its sequence number;
  * a retransmit (same seq, id and CRC as one of the last HISTORY commands)
    gets the reply it got the first time and is not executed again;
  * an out-of-range field is NACKed (detail = its index), nothing changes;
  * motion commands are refused while DISCONNECTED, until CLEAR;
  * motion commands and SET_* are refused (NACK "no session") until a HELLO
    since boot: a board that reset never moves for a host that does not
    know it reset, and the host learns of the reset at its next command;
  * the first frame after boot, and the first after a rejected chunk, come
    after one 0x00, so a frame of ours cut short (by a reset, or noise) ends
    there instead of swallowing the next one;
  * if a heartbeat timeout is armed and no valid frame arrives for that
    long, the motors stop (state STOPPED).
"""
from shared.protocol import frame as framing
from shared.protocol import messages as m
from shared.fixed import to_fixed
from shared.fuzzy_pid import SEED_FORWARD_GAINS, SEED_STEERING_GAINS, seed_tuning
from shared.kinematics import SetpointPlans
import struct

HISTORY = 4
LEAD_ZERO = b"\x00"

# The seed's gains (§2.5.2) and the built-in fuzzy-PID's forward tuning
# (shared/fuzzy_pid.py), Q16.16; fuzzy self-tuning off until asked for.
_TUNING = seed_tuning("forward")
DEFAULT_GAINS = tuple(
    [to_fixed(g, 16) for g in SEED_FORWARD_GAINS + SEED_STEERING_GAINS] + [0]
    + [to_fixed(g, 16) for g in (_TUNING.ke, _TUNING.kec) + _TUNING.scales])
# 65 mm wheels, 140 mm track, 192 ticks per wheel turn, disconnect beyond
# 40 ticks of left/right disagreement, PWM deadband 30.
DEFAULT_PARAMS = (65000, 140000, 192, 40, 30)

# The 8 seed setpoints as turn-then-straight plans (shared/kinematics.py) on a
# 300 mm grid, as whole (angle_deg, distance_mm) in messages.SETPOINTS order.
SETPOINT_GRID_MM = 300
_GRID = SetpointPlans(None, SETPOINT_GRID_MM)      # plan() needs no wheel geometry
SETPOINT_PLANS = tuple((to_fixed(_GRID.plan(name)[0], 0), to_fixed(_GRID.plan(name)[1], 0))
                       for name in m.SETPOINTS)
DEFAULT_CAPABILITIES = (m.CAP_TELEMETRY | m.CAP_OPEN_LOOP | m.CAP_WATCHDOG
                        | m.CAP_SETPOINTS)

TELEMETRY_FRAME_BYTES = framing.frame_length(m.BY_NAME["TELEMETRY"].size)

MOTION_STATES = (m.STATE_TURNING, m.STATE_MOVING, m.STATE_DRIVING)
# Refused with ERR_NO_SESSION while no HELLO has been seen since boot.
SESSION_COMMANDS = m.MOTION_COMMANDS + ("SET_GAINS", "SET_PARAMS", "SET_TELEMETRY")

_REJECT_ERROR = {
    framing.REJECT_CRC: m.ERR_BAD_CRC,
    # REJECT_SHORT is absent on purpose: a chunk too short for a header has
    # no seq or id to answer (docs/protocol.md, section 6.3).
    framing.REJECT_LENGTH: m.ERR_BAD_LENGTH,
    framing.REJECT_UNKNOWN_ID: m.ERR_UNKNOWN_ID,
    framing.REJECT_KIND: m.ERR_UNKNOWN_ID,
}

_ID = {}
for _spec in m.SPECS:
    _ID[_spec.name] = _spec.msg_id
del _spec


class Responder:
    def __init__(self, drive, build_id=0, capabilities=DEFAULT_CAPABILITIES, boot_ms=0):
        self.drive = drive
        self.build_id = build_id
        self.capabilities = capabilities
        self.decoder = framing.FrameDecoder()
        self.encoder = framing.FrameEncoder()
        self._telemetry_spec = m.BY_NAME["TELEMETRY"]
        self._telemetry_payload = bytearray(self._telemetry_spec.size)
        self.boot_ms = boot_ms
        self.on_command = None  # optional log hook: on_command(name, values, reply_name)
        self.power_on(boot_ms)

    def power_on(self, now_ms):
        """Everything a reset forgets (the test hook for 'the board reset')."""
        self.boot_ms = now_ms
        self.state = m.STATE_IDLE
        self.last_error = m.ERR_NONE
        self.gains = list(DEFAULT_GAINS)
        self.params = list(DEFAULT_PARAMS)
        self.session_id = 0
        self.lead_zero = True  # the next frame we send starts with 0x00
        self.watchdog_ms = 0
        self.last_rx_ms = now_ms
        self.telemetry_rate_hz = 0
        self.telemetry_seq = 0
        self._telemetry_base_ms = now_ms
        self._telemetry_count = 0
        self.history = []  # [seq, msg_id, crc, reply bytes], newest last
        self.nacks_sent = 0
        self.duplicates = 0
        self.watchdog_stops = 0
        self.telemetry_skipped = 0
        self.executed = {}  # command name -> times executed (for tests and logs)
        self._plan_distance_mm = None
        self._plan_speed_mm_s = 0
        self._start_left = 0
        self._start_right = 0
        self.decoder.reset()
        for i in range(len(self.decoder.counts)):
            self.decoder.counts[i] = 0
        self.drive.stop()
        self.drive.clear()
        self._configure_drive()

    # -- bytes in, bytes out ----------------------------------------------
    def receive(self, data, now_ms):
        """Feeds received bytes; returns the bytes to send back. Bytes that
        complete no command allocate nothing (no list, no join): only a reply
        does, once per command."""
        out = b""
        decoder = self.decoder
        for byte in data:
            result = decoder.feed_byte(byte)
            if result == framing.EMPTY:
                continue
            reply = b""
            if result != framing.FRAME:
                self.lead_zero = True  # the line is noisy: end any partial frame first
            if result == framing.FRAME:
                self.last_rx_ms = now_ms
                if decoder.kind == m.COMMAND:
                    reply = self._command(now_ms)
            elif (decoder.header_valid and decoder.version == m.PROTOCOL_VERSION
                  and decoder.kind == m.COMMAND and result in _REJECT_ERROR):
                # Advisory: the host retransmits at once instead of timing out.
                reply = self._nack(decoder.seq, decoder.msg_id, _REJECT_ERROR[result])
            if reply:
                if self.lead_zero:
                    reply = LEAD_ZERO + reply
                    self.lead_zero = False
                out = reply if not out else out + reply
        return out

    def tick(self, now_ms, tx_room=None):
        """Runs the autopilot and the watchdog; returns telemetry bytes, if due
        (a memoryview valid until the next call into this Responder: copy it
        before calling again). After warm-up it allocates nothing, idle or
        moving, telemetry included (the drive's update() permitting). tx_room: free bytes in the transmit buffer; a telemetry frame that does
        not fit is skipped (and counted) without using a sequence number, as
        the firmware does when Serial.availableForWrite() is too small."""
        self._run_autopilot(now_ms)
        if (self.watchdog_ms and self.state in MOTION_STATES
                and now_ms - self.last_rx_ms > self.watchdog_ms):
            self.drive.stop()
            self.state = m.STATE_STOPPED
            self._plan_distance_mm = None
            self.watchdog_stops += 1
        return self._telemetry(now_ms, tx_room)

    # -- commands -----------------------------------------------------------
    def _command(self, now_ms):
        decoder = self.decoder
        seq = decoder.seq
        msg_id = decoder.msg_id
        crc = decoder.crc
        for entry in self.history:
            if entry[0] == seq and entry[1] == msg_id and entry[2] == crc:
                self.duplicates += 1
                return entry[3]
        spec = m.BY_ID[msg_id]
        values = spec.unpack(decoder.payload)
        reply = self._execute(spec, values, seq, now_ms)
        if self.on_command is not None:
            self.on_command(spec.name, values, reply)
        if spec.name == "HELLO":
            self.history = []
        self.history.append([seq, msg_id, crc, reply])
        if len(self.history) > HISTORY:
            self.history.pop(0)
        return reply

    def _execute(self, spec, values, seq, now_ms):
        name = spec.name
        msg_id = spec.msg_id
        bad_field = spec.out_of_range(values)
        if bad_field >= 0:
            return self._nack(seq, msg_id, m.ERR_OUT_OF_RANGE, bad_field)
        if self.session_id == 0 and name in SESSION_COMMANDS:
            # No HELLO since this board booted: no host has armed the
            # watchdog, and the host that sent this may not know we reset.
            return self._nack(seq, msg_id, m.ERR_NO_SESSION)
        if name in m.MOTION_COMMANDS:
            if self.state == m.STATE_DISCONNECTED:
                return self._nack(seq, msg_id, m.ERR_DISCONNECTED)
            if self.state in (m.STATE_TURNING, m.STATE_MOVING) or (
                    self.state == m.STATE_DRIVING and name != "DRIVE_OPEN_LOOP"):
                return self._nack(seq, msg_id, m.ERR_BUSY)
        elif name in ("SET_PARAMS", "CLEAR") and self.state in MOTION_STATES:
            return self._nack(seq, msg_id, m.ERR_NOT_ALLOWED)
        elif name == "HEARTBEAT" and values[0] != self.session_id:
            # No HELLO since this board booted (or another host's since): the
            # host must say HELLO again.
            return self._nack(seq, msg_id, m.ERR_NO_SESSION)
        self.executed[name] = self.executed.get(name, 0) + 1
        handler = getattr(self, "_do_" + name.lower())
        return handler(seq, values, now_ms)

    def _do_hello(self, seq, values, now_ms):
        self.session_id = values[0]
        return self._reply(seq, "VERSION", (
            m.PROTOCOL_VERSION, self.build_id, self.capabilities, m.MAX_FRAME_BYTES,
            self.session_id))

    def _do_ping(self, seq, values, now_ms):
        return self._ack(seq, "PING")

    def _do_stop(self, seq, values, now_ms):
        self.drive.stop()
        self._plan_distance_mm = None
        if self.state in MOTION_STATES:
            self.state = m.STATE_STOPPED
        return self._ack(seq, "STOP")

    def _do_drive_open_loop(self, seq, values, now_ms):
        left_pwm, right_pwm, duration_ms = values
        self.drive.start_open_loop(left_pwm, right_pwm, duration_ms, now_ms)
        self.state = m.STATE_DRIVING
        return self._ack(seq, "DRIVE_OPEN_LOOP")

    def _do_move(self, seq, values, now_ms):
        self._start_move(values[0], values[1], now_ms)
        return self._ack(seq, "MOVE")

    def _do_turn(self, seq, values, now_ms):
        self._start_turn(values[0], values[1], now_ms)
        return self._ack(seq, "TURN")

    def _do_goto_setpoint(self, seq, values, now_ms):
        angle_deg, distance_mm = SETPOINT_PLANS[values[0]]
        self._plan_distance_mm = distance_mm
        self._plan_speed_mm_s = values[1]
        if angle_deg:
            self._start_turn(angle_deg, 90, now_ms)
        else:
            self._start_planned_move(now_ms)
        return self._ack(seq, "GOTO_SETPOINT")

    def _do_set_gains(self, seq, values, now_ms):
        self.gains = list(values)
        return self._ack(seq, "SET_GAINS")

    def _do_get_gains(self, seq, values, now_ms):
        return self._reply(seq, "GAINS", self.gains)

    def _do_set_params(self, seq, values, now_ms):
        self.params = list(values)
        self._configure_drive()
        return self._ack(seq, "SET_PARAMS")

    def _do_get_params(self, seq, values, now_ms):
        return self._reply(seq, "PARAMS", self.params)

    def _do_get_status(self, seq, values, now_ms):
        drive = self.drive
        counts = self.decoder.counts
        crc_errors = counts[framing.REJECT_CRC]
        other_errors = self.decoder.rejects - crc_errors
        return self._reply(seq, "STATUS", (
            self.state, self.last_error, drive.left_ticks, drive.right_ticks,
            _clamp32(int(drive.x_mm)), _clamp32(int(drive.y_mm)),
            _clamp32(int(drive.heading_rad * 180000.0 / 3.141592653589793)),
            (now_ms - self.boot_ms) & 0xFFFFFFFF,
            _u16(counts[framing.FRAME]), _u16(crc_errors), _u16(other_errors),
            _u16(self.nacks_sent), _u16(self.duplicates), self.telemetry_rate_hz,
            _u16(self.watchdog_stops)))

    def _do_clear(self, seq, values, now_ms):
        self.drive.clear()
        self.state = m.STATE_IDLE
        self.last_error = m.ERR_NONE
        self.nacks_sent = 0
        self.duplicates = 0
        self.watchdog_stops = 0
        for i in range(len(self.decoder.counts)):
            self.decoder.counts[i] = 0
        return self._ack(seq, "CLEAR")

    def _do_heartbeat(self, seq, values, now_ms):
        self.watchdog_ms = values[1]
        return self._ack(seq, "HEARTBEAT")

    def _do_set_telemetry(self, seq, values, now_ms):
        self.telemetry_rate_hz = values[0]
        self._telemetry_base_ms = now_ms
        self._telemetry_count = 0
        return self._ack(seq, "SET_TELEMETRY")

    # -- autopilot (the seed's Ch. 2.4, without physics) --------------------
    def force_disconnect(self):
        """Test hook: as if the encoders had disagreed beyond the limit."""
        self.drive.stop()
        self._plan_distance_mm = None
        self.state = m.STATE_DISCONNECTED

    def _configure_drive(self):
        p = self.params
        self.drive.configure(p[0], p[1], p[2], p[4])

    def _start_move(self, distance_mm, speed_mm_s, now_ms):
        self._start_left = self.drive.left_ticks
        self._start_right = self.drive.right_ticks
        self.drive.start_move(distance_mm, speed_mm_s, now_ms)
        self.state = m.STATE_MOVING

    def _start_turn(self, angle_deg, speed_deg_s, now_ms):
        self._start_left = self.drive.left_ticks
        self._start_right = self.drive.right_ticks
        self.drive.start_turn(angle_deg, speed_deg_s, now_ms)
        self.state = m.STATE_TURNING

    def _start_planned_move(self, now_ms):
        distance_mm = self._plan_distance_mm
        self._plan_distance_mm = None
        self._start_move(distance_mm, self._plan_speed_mm_s, now_ms)

    def _run_autopilot(self, now_ms):
        finished = self.drive.update(now_ms)
        state = self.state
        if state == m.STATE_MOVING or state == m.STATE_TURNING:
            left = self.drive.left_ticks - self._start_left
            right = self.drive.right_ticks - self._start_right
            # Straight: both wheels count alike; turning: they count opposite.
            discrepancy = left - right if state == m.STATE_MOVING else left + right
            if abs(discrepancy) > self.params[3]:
                self.force_disconnect()
                return
        if not finished:
            return
        if state == m.STATE_TURNING and self._plan_distance_mm is not None:
            self._start_planned_move(now_ms)
        elif state in MOTION_STATES:
            self.state = m.STATE_IDLE

    # -- telemetry ----------------------------------------------------------
    def _telemetry(self, now_ms, tx_room):
        rate = self.telemetry_rate_hz
        if not rate:
            return b""
        due = (now_ms - self._telemetry_base_ms) * rate // 1000
        if due < self._telemetry_count:
            return b""
        if due > self._telemetry_count + 1:  # fell behind: skip, never burst
            self._telemetry_count = due
        self._telemetry_count += 1
        if tx_room is not None and tx_room < TELEMETRY_FRAME_BYTES:
            self.telemetry_skipped += 1
            return b""
        drive = self.drive
        g = self.gains
        k = 3 if self.state == m.STATE_TURNING else 0  # steering gains while turning
        payload = self._telemetry_payload
        struct.pack_into(
            self._telemetry_spec.layout, payload, 0,
            (now_ms - self.boot_ms) & 0xFFFFFFFF, self.state,
            drive.left_ticks, drive.right_ticks,
            _clamp16(drive.left_speed_tps), _clamp16(drive.right_speed_tps),
            drive.left_pwm, drive.right_pwm, g[k], g[k + 1], g[k + 2])
        seq = self.telemetry_seq
        self.telemetry_seq = (seq + 1) & 0xFF
        lead = self.lead_zero
        self.lead_zero = False
        return self.encoder.encode(m.TELEMETRY, seq, self._telemetry_spec.msg_id, payload,
                                   m.PROTOCOL_VERSION, lead)

    # -- replies ------------------------------------------------------------
    def _reply(self, seq, name, values):
        spec = m.BY_NAME[name]
        return bytes(self.encoder.encode(m.REPLY, seq, spec.msg_id, spec.pack(values)))

    def _ack(self, seq, command_name):
        return self._reply(seq, "ACK", (_ID[command_name],))

    def _nack(self, seq, command_id, error, detail=m.NO_DETAIL):
        self.nacks_sent += 1
        self.last_error = error
        return self._reply(seq, "NACK", (command_id, error, detail, self.state))


def _u16(value):
    return value if value < 0xFFFF else 0xFFFF


def _clamp16(value):
    return -0x8000 if value < -0x8000 else (0x7FFF if value > 0x7FFF else value)


def _clamp32(value):
    return -0x80000000 if value < -0x80000000 else (0x7FFFFFFF if value > 0x7FFFFFFF else value)
