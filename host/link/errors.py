"""What can go wrong on the link, each as its own exception; the message
says what to do."""
from shared.drive.config import STALL_MS
from shared.errors import AlexError
from shared.protocol import messages as m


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


class MotionStalled(AlexError):
    """The motion stopped because no wheel moved while driven (STATUS
    last_error *stalled*): the robot did not get where it was sent."""

    def __init__(self, status):
        super().__init__(
            "the motion stalled: no wheel moved for %.1f s while driven, so the robot "
            "stopped at x %d mm y %d mm (a flat battery, the motors' supply off or "
            "unplugged, the wheels blocked?); send the motion again once it can move"
            % (STALL_MS / 1000.0, status["x_mm"], status["y_mm"]))



NACK_HINTS = {
    m.ERR_DISCONNECTED: "; the autopilot disconnected: send CLEAR first",
    m.ERR_BUSY: "; a motion is running: wait for it or send STOP",
    m.ERR_NOT_ALLOWED: "; stop the motion first",
    m.ERR_NO_SESSION: "; the robot has had no HELLO since it booted (it reset): reconnect",
}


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
            where = " (%s must be %d..%d)" % (
                field[m.FIELD_NAME], field[m.FIELD_MIN], field[m.FIELD_MAX])
        state_name = m.STATE_NAMES.get(state, str(state))
        super().__init__("%s NACKed: %s%s [robot %s]%s" % (
            command, self.error_name, where, state_name, NACK_HINTS.get(error, "")))
