"""The message table: the single source of truth for ids, payload layouts,
value ranges, error codes and autopilot states. docs/protocol.md describes
it, the tests check the doc against it, and the firmware's C header is
generated from it.

Payload fields are little-endian (the AVR's own order), packed with no
padding; struct codes: B u8, b i8, H u16, h i16, I u32, i i32.
Gains and fuzzy scale factors are Q16.16 signed int32 (1.0 == 65536),
the _q16 format of shared/fixed.py.
"""
import struct

# The version rule (docs/protocol.md, "Versions"): any change to an existing
# message (its layout, a field's range or meaning) or to a rule of the
# semantics bumps this; only a new message id, error code or capability bit
# does not. A robot speaks exactly one version. Version 2: STATUS.settings,
# SAVE, the narrower SET_GAINS ranges, CLEAR zeroes the encoder counts, the
# watchdog guards every motion, and ERR_VERSION.
PROTOCOL_VERSION = 2
MAX_FRAME_BYTES = 62  # whole frame on the wire, delimiter included: the Uno RX ring holds 63

# Message kinds: the header's type byte.
COMMAND = 0x01    # host -> robot; always answered by a REPLY with the same sequence number
REPLY = 0x02      # robot -> host; ACK, NACK or the data a query asked for
TELEMETRY = 0x03  # robot -> host; unsolicited, its own sequence counter shows loss
KIND_NAMES = {COMMAND: "COMMAND", REPLY: "REPLY", TELEMETRY: "TELEMETRY"}

# NACK error codes (also STATUS.last_error; 0 means none).
ERR_NONE = 0
ERR_BAD_CRC = 1
ERR_BAD_LENGTH = 2
ERR_UNKNOWN_ID = 3
ERR_OUT_OF_RANGE = 4
ERR_BUSY = 5
ERR_NOT_ALLOWED = 6
ERR_DISCONNECTED = 7
ERR_NO_SESSION = 8  # no HELLO since boot (the board reset), or another host's HELLO since
ERR_VERSION = 9     # the command's frame is of another protocol version (detail: the robot's)
ERR_SESSION_TAKEN = 10  # a HEARTBEAT of a session that another host's HELLO replaced
ERR_STALLED = 11    # STATUS.last_error only: the last motion stopped, its wheels not moving
ERROR_NAMES = {
    ERR_NONE: "none",
    ERR_BAD_CRC: "bad CRC",
    ERR_BAD_LENGTH: "bad length",
    ERR_UNKNOWN_ID: "unknown id",
    ERR_OUT_OF_RANGE: "value out of range",
    ERR_BUSY: "busy",
    ERR_NOT_ALLOWED: "not allowed in this state",
    ERR_DISCONNECTED: "disconnected",
    ERR_NO_SESSION: "no session",
    ERR_VERSION: "protocol version",
    ERR_SESSION_TAKEN: "session taken by another host",
    ERR_STALLED: "stalled",
}
NO_DETAIL = 0xFF  # NACK.detail when no field is at fault

# Autopilot states (STATUS.state, TELEMETRY.state, NACK.state).
STATE_IDLE = 0
STATE_TURNING = 1
STATE_MOVING = 2
STATE_DISCONNECTED = 3
STATE_STOPPED = 4
STATE_DRIVING = 5  # open-loop PWM from DRIVE_OPEN_LOOP
STATE_NAMES = {
    STATE_IDLE: "IDLE", STATE_TURNING: "TURNING", STATE_MOVING: "MOVING",
    STATE_DISCONNECTED: "DISCONNECTED", STATE_STOPPED: "STOPPED", STATE_DRIVING: "DRIVING",
}
# The states in which a motion runs (the watchdog stops them; STOP ends them).
MOTION_STATES = (STATE_TURNING, STATE_MOVING, STATE_DRIVING)

# STATUS.settings: where the gains and parameters in use came from at boot
# (shared/drive/settings_image.py, the EEPROM image SAVE writes).
SETTINGS_DEFAULTS = 0  # nothing stored (an erased EEPROM): the defaults
SETTINGS_LOADED = 1    # the stored image, loaded at power-on
SETTINGS_REJECTED = 2  # an image is stored but failed a check (CRC, ...): the defaults
SETTINGS_NAMES = {
    SETTINGS_DEFAULTS: "defaults (no saved image)",
    SETTINGS_LOADED: "the saved image",
    SETTINGS_REJECTED: "defaults (the saved image was rejected)",
}

# The seed's 8 setpoints (Fig 2.3); GOTO_SETPOINT carries an index into this
# tuple. The same order as shared.kinematics.SETPOINT_NAMES (a test checks):
# the protocol imports nothing of the robot.
SETPOINTS = ("LF", "L", "LB", "F", "B", "RF", "R", "RB")

# The link watchdog (docs/protocol.md 6.4): a motion runs only while valid
# command frames keep arriving. The first motion command or HEARTBEAT after
# boot arms it, and nothing disarms it but a reset; HEARTBEAT.timeout_ms sets
# the time without a valid command frame after which a motion is stopped,
# 0 meaning the default. So a host that never sends HEARTBEAT still has its
# robot stop within WATCHDOG_DEFAULT_MS of going silent.
WATCHDOG_DEFAULT_MS = 250
WATCHDOG_MAX_MS = 1000
# The reference host's HEARTBEAT period (docs/protocol.md 6.4): a beat may be
# 170 ms late, or one lost and the next 90 ms late, before a false stop.
HEARTBEAT_PERIOD_MS = 80

# Capability bits (VERSION.capabilities).
CAP_FUZZY_PID = 0x0001
CAP_TELEMETRY = 0x0002
CAP_OPEN_LOOP = 0x0004
CAP_WATCHDOG = 0x0008
CAP_SETPOINTS = 0x0010
CAP_IDENTITY = 0x0020   # GET_IDENTITY and ERR_SESSION_TAKEN
CAPABILITY_NAMES = {
    CAP_FUZZY_PID: "fuzzy-pid", CAP_TELEMETRY: "telemetry", CAP_OPEN_LOOP: "open-loop",
    CAP_WATCHDOG: "watchdog", CAP_SETPOINTS: "setpoints", CAP_IDENTITY: "identity",
}

# SET_GAINS ranges: what the Uno's integer PID holds (shared/pid_uno.py puts
# kp and kd at 2**-8 and ki at 2**-16 in int16 mantissas; shared/fuzzy_pid_uno.py
# holds ke and kec in whole Q12 steps per tick). Kept here as numbers, so that
# this module imports nothing of the controllers; a test checks they agree.
Q16_MAX_KP_KD = 32767 << 8      # 127.996 per control tick
Q16_MAX_KI = 32767              # 0.49998 per control tick
Q16_MIN_FUZZY_INPUT = 8         # ke, kec: 1/8192 ...
Q16_MAX_FUZZY_INPUT = 32767 << 4  # ... to 7.9998 universe units per tick

# Field: (name, struct code, lowest, highest). Ranges are inclusive; a
# command field outside its range is NACKed with ERR_OUT_OF_RANGE and
# NACK.detail = the field's index.
_GAIN_FIELDS = (
    ("kp_f_q16", "i", 0, Q16_MAX_KP_KD),
    ("ki_f_q16", "i", 0, Q16_MAX_KI),
    ("kd_f_q16", "i", 0, Q16_MAX_KP_KD),
    ("kp_a_q16", "i", 0, Q16_MAX_KP_KD),
    ("ki_a_q16", "i", 0, Q16_MAX_KI),
    ("kd_a_q16", "i", 0, Q16_MAX_KP_KD),
    ("fuzzy", "B", 0, 1),
    ("ke_q16", "i", Q16_MIN_FUZZY_INPUT, Q16_MAX_FUZZY_INPUT),
    ("kec_q16", "i", Q16_MIN_FUZZY_INPUT, Q16_MAX_FUZZY_INPUT),
    ("kp_scale_q16", "i", 0, Q16_MAX_KP_KD),
    ("ki_scale_q16", "i", 0, Q16_MAX_KI),
    ("kd_scale_q16", "i", 0, Q16_MAX_KP_KD),
)
_PARAM_FIELDS = (
    ("wheel_diameter_um", "I", 10000, 500000),
    ("track_um", "I", 20000, 1000000),
    ("ticks_per_rev", "H", 1, 20000),
    ("disconnect_limit_ticks", "H", 1, 20000),
    ("pwm_deadband", "B", 0, 254),
)
U8 = (0, 0xFF)
U16 = (0, 0xFFFF)
U32 = (0, 0xFFFFFFFF)
I16 = (-0x8000, 0x7FFF)
I32 = (-0x80000000, 0x7FFFFFFF)

# (name, id, kind, fields, reply name for commands); a field is
# (name, struct format, min, max), read through these indices:
FIELD_NAME = 0
FIELD_FORMAT = 1
FIELD_MIN = 2
FIELD_MAX = 3
MESSAGES = (
    # ids 0x01 HELLO, 0x41 VERSION and 0x43 NACK are frozen for every
    # protocol version, so that any host and any robot can at least learn
    # each other's version, and a host of another version is told so.
    ("HELLO", 0x01, COMMAND, (("session_id", "H", 1, 0xFFFF),), "VERSION"),
    ("PING", 0x02, COMMAND, (), "ACK"),
    ("STOP", 0x03, COMMAND, (), "ACK"),
    ("DRIVE_OPEN_LOOP", 0x04, COMMAND, (
        ("left_pwm", "h", -255, 255),
        ("right_pwm", "h", -255, 255),
        ("duration_ms", "H", 0, 10000),
    ), "ACK"),
    ("MOVE", 0x05, COMMAND, (
        ("distance_mm", "h", -5000, 5000),
        ("speed_mm_s", "H", 10, 1000),
    ), "ACK"),
    ("TURN", 0x06, COMMAND, (
        ("angle_deg", "h", -360, 360),
        ("speed_deg_s", "H", 5, 720),
    ), "ACK"),
    ("GOTO_SETPOINT", 0x07, COMMAND, (
        ("setpoint", "B", 0, len(SETPOINTS) - 1),
        ("speed_mm_s", "H", 10, 1000),
    ), "ACK"),
    ("SET_GAINS", 0x08, COMMAND, _GAIN_FIELDS, "ACK"),
    ("GET_GAINS", 0x09, COMMAND, (), "GAINS"),
    ("SET_PARAMS", 0x0A, COMMAND, _PARAM_FIELDS, "ACK"),
    ("GET_PARAMS", 0x0B, COMMAND, (), "PARAMS"),
    ("GET_STATUS", 0x0C, COMMAND, (), "STATUS"),
    ("CLEAR", 0x0D, COMMAND, (), "ACK"),
    ("HEARTBEAT", 0x0E, COMMAND, (
        ("session_id", "H", 1, 0xFFFF),  # 0 is what a robot holds before any HELLO
        ("timeout_ms", "H", 0, WATCHDOG_MAX_MS),  # 0: WATCHDOG_DEFAULT_MS
    ), "ACK"),
    ("SET_TELEMETRY", 0x0F, COMMAND, (("rate_hz", "H", 0, 500),), "ACK"),
    ("SAVE", 0x10, COMMAND, (), "ACK"),  # the gains and parameters in use, to EEPROM
    ("GET_IDENTITY", 0x11, COMMAND, (), "IDENTITY"),  # who answers (shared/drive/identity.py)

    ("VERSION", 0x41, REPLY, (
        ("protocol_version", "B") + U8,
        ("build_id", "I") + U32,
        ("capabilities", "H") + U16,
        ("max_frame_bytes", "B") + U8,
        ("session_id", "H") + U16,
    ), None),
    ("ACK", 0x42, REPLY, (("command_id", "B") + U8,), None),
    ("NACK", 0x43, REPLY, (
        ("command_id", "B") + U8,
        ("error", "B") + U8,
        ("detail", "B") + U8,
        ("state", "B") + U8,
    ), None),
    ("GAINS", 0x44, REPLY, _GAIN_FIELDS, None),
    ("PARAMS", 0x45, REPLY, _PARAM_FIELDS, None),
    ("STATUS", 0x46, REPLY, (
        ("state", "B") + U8,
        ("last_error", "B") + U8,
        ("left_ticks", "i") + I32,
        ("right_ticks", "i") + I32,
        ("x_mm", "i") + I32,
        ("y_mm", "i") + I32,
        ("heading_mdeg", "i") + I32,
        ("uptime_ms", "I") + U32,
        ("frames_ok", "H") + U16,
        ("crc_errors", "H") + U16,
        ("other_errors", "H") + U16,
        ("nacks_sent", "H") + U16,
        ("duplicates", "H") + U16,
        ("telemetry_rate_hz", "H") + U16,
        ("watchdog_stops", "H") + U16,
        ("settings", "B") + U8,  # SETTINGS_*
    ), None),

    ("IDENTITY", 0x47, REPLY, (
        ("robot_id", "I") + U32,       # 0: none drawn yet (no HELLO since the EEPROM was blank)
        ("boot_count", "H") + U16,     # one more at every power-on
        ("uptime_ms", "I") + U32,
        ("build_id", "I") + U32,
    ), None),
    ("TELEMETRY", 0x61, TELEMETRY, (
        ("time_ms", "I") + U32,
        ("state", "B") + U8,
        ("left_ticks", "i") + I32,
        ("right_ticks", "i") + I32,
        ("left_speed_tps", "h") + I16,
        ("right_speed_tps", "h") + I16,
        ("left_pwm", "h") + I16,
        ("right_pwm", "h") + I16,
        ("kp_q16", "i") + I32,
        ("ki_q16", "i") + I32,
        ("kd_q16", "i") + I32,
    ), None),
)

MOTION_COMMANDS = ("DRIVE_OPEN_LOOP", "MOVE", "TURN", "GOTO_SETPOINT")


class MessageSpec:
    """One row of the table, with its struct layout compiled."""

    def __init__(self, name, msg_id, kind, fields, reply):
        self.name = name
        self.msg_id = msg_id
        self.kind = kind
        self.fields = fields
        self.field_names = tuple(f[FIELD_NAME] for f in fields)
        self.reply = reply
        self.layout = "<" + "".join(f[FIELD_FORMAT] for f in fields)
        self.size = struct.calcsize(self.layout)

    def pack(self, values):
        return struct.pack(self.layout, *values)

    def unpack(self, payload):
        return struct.unpack(self.layout, payload)

    def out_of_range(self, values):
        """Index of the first field outside its range, or -1."""
        for index in range(len(self.fields)):
            field = self.fields[index]
            value = values[index]
            if value < field[FIELD_MIN] or value > field[FIELD_MAX]:
                return index
        return -1

    def __repr__(self):
        return "MessageSpec(%s, 0x%02X)" % (self.name, self.msg_id)


SPECS = tuple(MessageSpec(*row) for row in MESSAGES)
BY_NAME = {}
BY_ID = {}
# Flat tables for the decoder: no dict lookup per frame, and the firmware
# generator emits the same two arrays.
PAYLOAD_SIZE = bytearray(b"\xff" * 256)  # 0xFF: no such id
KIND_OF_ID = bytearray(256)               # 0: no such id
for _spec in SPECS:
    BY_NAME[_spec.name] = _spec
    BY_ID[_spec.msg_id] = _spec
    PAYLOAD_SIZE[_spec.msg_id] = _spec.size
    KIND_OF_ID[_spec.msg_id] = _spec.kind
del _spec

# Version-independent ids (see above).
ID_HELLO = 0x01
ID_VERSION = 0x41


def spec(name_or_id):
    if isinstance(name_or_id, int):
        return BY_ID[name_or_id]
    return BY_NAME[name_or_id]


def pack(name, values):
    return BY_NAME[name].pack(values)
