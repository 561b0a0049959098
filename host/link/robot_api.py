"""The robot's commands by name, in the operator's units, over request()."""
from shared.protocol import messages as m

from host.link.errors import OutOfRange
from host.link.gains import gains_from_wire, gains_to_wire

# SAVE answers after the EEPROM write: up to ~0.22 s for the whole image on
# the AVR (3.4 ms a byte, docs/protocol.md), so it gets longer than a query.
SAVE_TIMEOUT_S = 1.0


class RobotApi:
    """Mixed into Session, which provides request() and set_telemetry()."""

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
        self._robot_uptime_seen_ms = fields["uptime_ms"]
        fields["state_name"] = m.STATE_NAMES.get(fields["state"], str(fields["state"]))
        fields["last_error_name"] = m.ERROR_NAMES.get(fields["last_error"], str(fields["last_error"]))
        fields["settings_name"] = m.SETTINGS_NAMES.get(fields["settings"],
                                                       "unknown (%d)" % fields["settings"])
        return fields

    def gains_raw(self):
        return self.request("GET_GAINS").fields

    def gains(self):
        """Gains as floats (Q16.16 on the wire), fuzzy as a bool."""
        return gains_from_wire(self.gains_raw())

    def set_gains(self, **changes):
        """Changes some gains (floats, by name without _q16); the rest stay.
        Returns the gains as the robot applied them (read back: its PID holds
        each gain at a fixed binary point, docs/protocol.md)."""
        values = gains_to_wire(self.gains_raw(), changes)
        self.request("SET_GAINS", values)
        return self.gains()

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

    def save(self):
        """The gains and parameters in use, to the robot's EEPROM (SAVE)."""
        return self.request("SAVE", timeout_s=max(self.timeout_s, SAVE_TIMEOUT_S))

    def set_telemetry(self, rate_hz):
        self.request("SET_TELEMETRY", (rate_hz,))
        self.telemetry_rate_hz = rate_hz
