"""The robot: the command table over the brain, the link watchdog, telemetry.

The protocol endpoint (shared/protocol/endpoint.py) hands each decoded
command to handle_command(), which checks it against the robot's state and
calls one handler from COMMANDS, a plain table from message id to function
in the style of Pybricks' pbsys_command(): bytes are decoded elsewhere, and a
handler only turns a command into a call on the brain and a reply.

Rules (docs/protocol.md, "Semantics"):
  * an out-of-range field is NACKed (detail = its index), nothing changes;
    so are gains or parameters the integer path cannot hold (detail 255);
  * motion commands are refused while DISCONNECTED, until CLEAR;
  * motion commands and SET_* are refused (NACK "no session") until a HELLO
    since boot: a board that reset never moves for a host that does not
    know it reset, and the host learns of the reset at its next command;
  * the link watchdog: once armed (by the first motion command or HEARTBEAT
    since boot; nothing disarms it), a motion with no valid command frame
    for the timeout (HEARTBEAT's, or WATCHDOG_DEFAULT_MS) is stopped
    (STOPPED), so a robot whose host vanishes stops by itself;
  * CLEAR also zeroes the encoder counts (and so the odometry's origin);
  * a HELLO of another protocol version gets VERSION, so that host learns
    ours, but does not take the session;
  * SAVE writes the gains and parameters in use to the storage (the EEPROM,
    a bytearray here) and is refused while a motion runs; power_on() loads a
    valid stored image instead of the boot defaults (settings_image.py: two
    slots, so a SAVE cut short leaves the settings of before it);
  * the identity (identity.py): power_on() counts the boot, the first HELLO
    a blank EEPROM sees draws the robot id, GET_IDENTITY reports both; a
    HEARTBEAT of a session another host's HELLO replaced gets
    ERR_SESSION_TAKEN (ERR_NO_SESSION before any HELLO since boot).

tick(now_ms, left_ticks, right_ticks) is called as often as the caller likes
(the twin: every millisecond); the brain runs once per CONTROL_PERIOD_MS. After
warm-up it allocates nothing, telemetry included.
"""
import struct

from shared.drive import config
from shared.drive import identity
from shared.drive import settings_image
from shared.drive.brain import DriveBrain
from shared.errors import ConfigError
from shared.protocol import frame as framing
from shared.protocol import messages as m
from shared.protocol.endpoint import Endpoint

DEFAULT_CAPABILITIES = (m.CAP_FUZZY_PID | m.CAP_TELEMETRY | m.CAP_OPEN_LOOP | m.CAP_WATCHDOG
                        | m.CAP_SETPOINTS | m.CAP_IDENTITY)
TELEMETRY_FRAME_BYTES = framing.frame_length(m.BY_NAME["TELEMETRY"].size)
# Refused with ERR_NO_SESSION while no HELLO has been seen since boot.
SESSION_COMMANDS = m.MOTION_COMMANDS + ("SET_GAINS", "SET_PARAMS", "SET_TELEMETRY", "SAVE")
_SESSION_IDS = tuple(m.BY_NAME[name].msg_id for name in SESSION_COMMANDS)
_ID = dict((spec.name, spec.msg_id) for spec in m.SPECS)


class Robot:
    def __init__(self, brain=None, build_id=0, capabilities=DEFAULT_CAPABILITIES, boot_ms=0,
                 storage=None, identity_seed=0):
        self.brain = brain or DriveBrain()
        # The EEPROM: survives power_on(), which is its point. An erased one
        # unless the caller brings its own (the twin's --eeprom file).
        self.storage = settings_image.blank_eeprom() if storage is None else storage
        self.on_storage_write = None  # optional hook: on_storage_write(address, data)
        # Mixed into a new robot id's seed (with the first HELLO's ms, as the
        # Uno mixes its timers): the twin gives each robot its own.
        self.identity_seed = identity_seed
        # What a reset comes back to: the gains and parameters the brain was
        # built with (the firmware's compiled-in defaults).
        self.boot_params = self.brain.params
        self.boot_gains = self.brain.gains.copy()
        self.build_id = build_id
        self.capabilities = capabilities
        self.endpoint = Endpoint(self, boot_ms)
        self._telemetry_spec = m.BY_NAME["TELEMETRY"]
        self._telemetry_payload = bytearray(self._telemetry_spec.size)
        self.on_command = None  # optional log hook: on_command(name, values, reply_bytes)
        self.power_on(boot_ms)

    def power_on(self, now_ms):
        """Everything a reset forgets (the test hook for 'the board reset'):
        the encoder counters restart at 0; gains and parameters are the stored
        ones if the storage holds a valid image, else the boot ones."""
        self.boot_ms = now_ms
        self.endpoint.power_on(now_ms)
        brain = self.brain
        brain.power_on()
        self.settings_status = self._load_settings()
        self.robot_id, self.boot_count = identity.power_on(self.storage)
        if self.robot_id != identity.NO_ROBOT_ID:
            self._stored(identity.IDENTITY_ADDRESS, identity.IDENTITY_BYTES)
        self.session_id = 0
        self.watchdog_ms = 0          # HEARTBEAT's timeout; 0: WATCHDOG_DEFAULT_MS
        self.watchdog_armed = False
        self.watchdog_stops = 0
        self.telemetry_rate_hz = 0
        self.telemetry_skipped = 0
        self._telemetry_base_ms = now_ms
        self._telemetry_count = 0
        self.next_control_ms = now_ms
        self.ticked = False           # whether the last tick() ran the brain
        self.encoders_zeroed = False  # the counters' zero is taken at the first tick
        self.left_offset = 0
        self.right_offset = 0
        self.executed = {}  # command name -> times executed (for tests and logs)

    def _stored(self, address, count):
        if self.on_storage_write is not None:
            self.on_storage_write(address, bytes(self.storage[address:address + count]))

    def _load_settings(self):
        """Configures the brain from the stored image, or from the boot
        defaults; returns the STATUS.settings value that says which."""
        brain = self.brain
        # The two slots' rule (settings_image.find): the valid slot of the
        # newer generation, so a SAVE cut short boots on the settings of before.
        gains, params, _, check = settings_image.load(self.storage)
        status = m.SETTINGS_DEFAULTS if check == settings_image.IMAGE_BLANK else m.SETTINGS_REJECTED
        if gains is not None:
            try:
                brain.configure(params)
                brain.set_gains(gains)
                return m.SETTINGS_LOADED
            except ConfigError:
                # In range on the wire but not for this build's integer path
                # (an image from another firmware): as bad as a bad CRC.
                status = m.SETTINGS_REJECTED
        brain.configure(self.boot_params)
        brain.set_gains(self.boot_gains)
        return status

    @property
    def state(self):
        return self.brain.state

    @property
    def left_pwm(self):
        return self.brain.left_pwm

    @property
    def right_pwm(self):
        return self.brain.right_pwm

    # -- bytes in, bytes out ----------------------------------------------
    def receive(self, data, now_ms):
        return self.endpoint.receive(data, now_ms)

    def tick(self, now_ms, left_ticks=0, right_ticks=0, tx_room=None):
        """control() then telemetry(): the brain when its period is due, the
        link watchdog, and the telemetry bytes, if due (a memoryview valid
        until the next call into this Robot: copy it before calling again).
        The firmware's loop makes the same two calls with its motors' write
        between them (the timed control tick ends there)."""
        self.control(now_ms, left_ticks, right_ticks)
        self.after_control()
        return self.telemetry(now_ms, tx_room)

    def after_control(self):
        """What tick() also does before its telemetry, deferred by the brain's
        control() to after the motors' write (brain.py finish_tick: the pose,
        a GOTO_SETPOINT's straight leg's set-up), in a pass that ran it."""
        if self.ticked:
            self.brain.finish_tick()

    def control_due(self, now_ms):
        """Whether control() at now_ms runs the brain."""
        return now_ms - self.next_control_ms >= 0

    def commands_open(self, now_ms):
        """Whether received bytes are handled at now_ms, after control():
        not while the next control tick is COMMAND_GUARD_MS or less away
        (config.py says why). The sketch's loop and the twin's Python brain
        both ask, and hold the bytes until it says yes; at the latest that is
        the tick's own pass, after its motors' write."""
        return self.next_control_ms - now_ms > config.COMMAND_GUARD_MS

    def control(self, now_ms, left_ticks=0, right_ticks=0):
        """Runs the brain when its period is due, and the link watchdog."""
        if not self.encoders_zeroed:
            self.left_offset = left_ticks
            self.right_offset = right_ticks
            self.encoders_zeroed = True
        brain = self.brain
        self.ticked = self.control_due(now_ms)
        if self.ticked:
            self.next_control_ms += config.CONTROL_PERIOD_MS
            if now_ms - self.next_control_ms >= 0:  # fell behind: resynchronise, never burst
                self.next_control_ms = now_ms + config.CONTROL_PERIOD_MS
            brain.control(now_ms, left_ticks - self.left_offset, right_ticks - self.right_offset)
        if (self.watchdog_armed and brain.state in m.MOTION_STATES
                and now_ms - self.endpoint.last_rx_ms >= self.watchdog_timeout_ms()):
            brain.stop()
            self.watchdog_stops += 1

    # -- commands -------------------------------------------------------------
    def handle_command(self, spec, values, seq, now_ms):
        """The checks every command passes, then its handler from COMMANDS."""
        msg_id = spec.msg_id
        endpoint = self.endpoint
        bad_field = spec.out_of_range(values)
        if bad_field >= 0:
            reply = endpoint.nack(seq, msg_id, m.ERR_OUT_OF_RANGE, bad_field)
        elif self.session_id == 0 and msg_id in _SESSION_IDS:
            # No HELLO since this board booted: no host has armed the
            # watchdog, and the host that sent this may not know we reset.
            reply = endpoint.nack(seq, msg_id, m.ERR_NO_SESSION)
        else:
            error = self._refusal(spec.name, values)
            if error:
                reply = endpoint.nack(seq, msg_id, error)
            else:
                self.executed[spec.name] = self.executed.get(spec.name, 0) + 1
                reply = COMMANDS[msg_id](self, seq, values, now_ms)
        if self.on_command is not None:
            self.on_command(spec.name, values, reply)
        return reply

    def _refusal(self, name, values):
        state = self.brain.state
        if name in m.MOTION_COMMANDS:
            if state == m.STATE_DISCONNECTED:
                return m.ERR_DISCONNECTED
            if state in (m.STATE_TURNING, m.STATE_MOVING) or (
                    state == m.STATE_DRIVING and name != "DRIVE_OPEN_LOOP"):
                return m.ERR_BUSY
        elif name in ("SET_PARAMS", "CLEAR", "SAVE") and state in m.MOTION_STATES:
            return m.ERR_NOT_ALLOWED
        elif name == "HEARTBEAT" and values[0] != self.session_id:
            # No HELLO since this board booted: the host must say HELLO again;
            # or another host's HELLO since: this host has lost the robot.
            return m.ERR_NO_SESSION if self.session_id == 0 else m.ERR_SESSION_TAKEN
        return m.ERR_NONE

    def watchdog_timeout_ms(self):
        """How long a motion runs without a valid command frame."""
        return self.watchdog_ms or m.WATCHDOG_DEFAULT_MS

    def status_values(self, now_ms):
        brain = self.brain
        counts = self.endpoint.decoder.counts
        crc_errors = counts[framing.REJECT_CRC]
        other_errors = self.endpoint.decoder.rejects - crc_errors
        # last_error: while the last motion's stall stopped the robot, that
        # (until the next motion, CLEAR or a reset); else the last NACK's.
        last_error = m.ERR_STALLED if brain.stalled else self.endpoint.last_error
        return (brain.state, last_error, brain.last_left, brain.last_right,
                brain.x_mm(), brain.y_mm(), brain.heading_mdeg(),
                (now_ms - self.boot_ms) & 0xFFFFFFFF,
                _u16(counts[framing.FRAME]), _u16(crc_errors), _u16(other_errors),
                _u16(self.endpoint.nacks_sent), _u16(self.endpoint.duplicates),
                self.telemetry_rate_hz, _u16(self.watchdog_stops), self.settings_status)

    # -- telemetry ----------------------------------------------------------
    def telemetry(self, now_ms, tx_room=None):
        """The telemetry bytes, if a frame is due (b"" if not). tx_room: free
        bytes in the transmit buffer; a frame that does not fit is skipped
        (and counted) without using a sequence number, as the firmware does
        when its TX ring is too full."""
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
        brain = self.brain
        gains = brain.left_controller.gains_q16  # in use, after fuzzy tuning
        struct.pack_into(
            self._telemetry_spec.layout, self._telemetry_payload, 0,
            (now_ms - self.boot_ms) & 0xFFFFFFFF, brain.state,
            brain.last_left, brain.last_right,
            _clamp16(brain.left_speed_tps), _clamp16(brain.right_speed_tps),
            brain.left_pwm, brain.right_pwm, gains[0], gains[1], gains[2])
        return self.endpoint.telemetry(self._telemetry_payload)


# -- the command table: one function per command ------------------------------
def _hello(robot, seq, values, now_ms):
    # A host of another version learns ours from VERSION, and that is all:
    # it cannot command this robot, so it takes no session from the host
    # that can (VERSION then names the session in place).
    if robot.endpoint.decoder.version == m.PROTOCOL_VERSION:
        robot.session_id = values[0]
        robot.endpoint.forget_history()
        if robot.robot_id == identity.NO_ROBOT_ID:
            # A blank EEPROM's first HELLO: the robot's id for good.
            robot.robot_id = identity.new_robot_id(now_ms ^ robot.identity_seed)
            identity.write(robot.storage, robot.robot_id, robot.boot_count)
            robot._stored(identity.IDENTITY_ADDRESS, identity.IDENTITY_BYTES)
    return robot.endpoint.reply(seq, "VERSION", (
        m.PROTOCOL_VERSION, robot.build_id, robot.capabilities, m.MAX_FRAME_BYTES,
        robot.session_id))


def _ping(robot, seq, values, now_ms):
    return robot.endpoint.ack(seq, _ID["PING"])


def _stop(robot, seq, values, now_ms):
    robot.brain.stop()
    return robot.endpoint.ack(seq, _ID["STOP"])


def _drive_open_loop(robot, seq, values, now_ms):
    robot.watchdog_armed = True
    robot.brain.start_open_loop(values[0], values[1], values[2], now_ms)
    return robot.endpoint.ack(seq, _ID["DRIVE_OPEN_LOOP"])


def _move(robot, seq, values, now_ms):
    robot.watchdog_armed = True
    robot.brain.start_move(values[0], values[1])
    return robot.endpoint.ack(seq, _ID["MOVE"])


def _turn(robot, seq, values, now_ms):
    robot.watchdog_armed = True
    robot.brain.start_turn(values[0], values[1])
    return robot.endpoint.ack(seq, _ID["TURN"])


def _goto_setpoint(robot, seq, values, now_ms):
    robot.watchdog_armed = True
    robot.brain.start_setpoint(values[0], values[1])
    return robot.endpoint.ack(seq, _ID["GOTO_SETPOINT"])


def _set_gains(robot, seq, values, now_ms):
    try:
        robot.brain.set_gains(config.Gains.from_wire(values))
    except ConfigError:
        return robot.endpoint.nack(seq, _ID["SET_GAINS"], m.ERR_OUT_OF_RANGE)
    return robot.endpoint.ack(seq, _ID["SET_GAINS"])


def _get_gains(robot, seq, values, now_ms):
    return robot.endpoint.reply(seq, "GAINS", robot.brain.applied_gains().to_wire())


def _set_params(robot, seq, values, now_ms):
    try:
        robot.brain.configure(config.DriveParams.from_wire(values))
    except ConfigError:
        return robot.endpoint.nack(seq, _ID["SET_PARAMS"], m.ERR_OUT_OF_RANGE)
    return robot.endpoint.ack(seq, _ID["SET_PARAMS"])


def _save(robot, seq, values, now_ms):
    # The values as set (what SET_GAINS carried), not as applied: loading them
    # at power-on then rebuilds exactly the controllers this robot runs now.
    brain = robot.brain
    try:
        image = settings_image.encode(brain.gains, brain.params)
    except settings_image.SettingsImageError:
        # Only boot values given in code can be outside the wire's ranges;
        # storing them would make an image no boot accepts.
        return robot.endpoint.nack(seq, _ID["SAVE"], m.ERR_OUT_OF_RANGE)
    # Into the slot power-on did not choose, sealed by its last write
    # (settings_image.save_writes); nothing when the chosen one holds image.
    storage = robot.storage
    for address, data in settings_image.save_writes(storage, image):
        storage[address:address + len(data)] = data
        robot._stored(address, len(data))
    return robot.endpoint.ack(seq, _ID["SAVE"])


def _get_params(robot, seq, values, now_ms):
    return robot.endpoint.reply(seq, "PARAMS", robot.brain.params.to_wire())


def _get_status(robot, seq, values, now_ms):
    return robot.endpoint.reply(seq, "STATUS", robot.status_values(now_ms))


def _clear(robot, seq, values, now_ms):
    # The counts restart at 0 here: the encoders' zero moves to where the
    # wheels are now, and the brain counts from 0 with the odometry.
    brain = robot.brain
    robot.left_offset += brain.last_left
    robot.right_offset += brain.last_right
    brain.clear()
    brain.zero_counts()
    robot.endpoint.clear_counters()
    robot.endpoint.last_error = m.ERR_NONE
    robot.watchdog_stops = 0
    return robot.endpoint.ack(seq, _ID["CLEAR"])


def _heartbeat(robot, seq, values, now_ms):
    robot.watchdog_ms = values[1]
    robot.watchdog_armed = True
    return robot.endpoint.ack(seq, _ID["HEARTBEAT"])


def _get_identity(robot, seq, values, now_ms):
    return robot.endpoint.reply(seq, "IDENTITY", (
        robot.robot_id, robot.boot_count, (now_ms - robot.boot_ms) & 0xFFFFFFFF, robot.build_id))


def _set_telemetry(robot, seq, values, now_ms):
    robot.telemetry_rate_hz = values[0]
    robot._telemetry_base_ms = now_ms
    robot._telemetry_count = 0
    return robot.endpoint.ack(seq, _ID["SET_TELEMETRY"])


COMMANDS = {
    _ID["HELLO"]: _hello,
    _ID["PING"]: _ping,
    _ID["STOP"]: _stop,
    _ID["DRIVE_OPEN_LOOP"]: _drive_open_loop,
    _ID["MOVE"]: _move,
    _ID["TURN"]: _turn,
    _ID["GOTO_SETPOINT"]: _goto_setpoint,
    _ID["SET_GAINS"]: _set_gains,
    _ID["GET_GAINS"]: _get_gains,
    _ID["SET_PARAMS"]: _set_params,
    _ID["GET_PARAMS"]: _get_params,
    _ID["GET_STATUS"]: _get_status,
    _ID["CLEAR"]: _clear,
    _ID["HEARTBEAT"]: _heartbeat,
    _ID["SET_TELEMETRY"]: _set_telemetry,
    _ID["SAVE"]: _save,
    _ID["GET_IDENTITY"]: _get_identity,
}


def _u16(value):
    return value if value < 0xFFFF else 0xFFFF


def _clamp16(value):
    return -0x8000 if value < -0x8000 else (0x7FFF if value > 0x7FFF else value)
