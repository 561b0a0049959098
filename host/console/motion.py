"""The console's motion commands: f, b, l, r, goto, drive, check, stop,
clear, wait, sleep (a mixin of Console)."""

from shared.protocol import messages as m

from host.console import wheel_check
from host.console.args import UsageError, _args, _int, _seconds
from host.link.errors import MotionStalled
from host.link.session import LinkTimeout


class MotionCommands:
    # -- motion ---------------------------------------------------------------
    def _move(self, line, sign, name):
        usage = "%s MM [SPEED_MM_S]   e.g. '%s 200'" % (name, name)
        words = _args(line, 1, 2, usage)
        distance = _int(words[0], "the distance in mm", "%s 200" % name)
        speed = _int(words[1], "the speed in mm/s", "%s 200 150" % name) if len(words) > 1 \
            else self.speed_mm_s
        if distance < 0:
            raise UsageError("the distance must be positive (use %s for the other way)" % (
                "b" if name == "f" else "f"))
        self.session.move(sign * distance, speed)
        self.say("ok")

    def do_f(self, line):
        """f MM [SPEED_MM_S]: forward by MM millimetres."""
        self._move(line, 1, "f")

    def do_b(self, line):
        """b MM [SPEED_MM_S]: backward by MM millimetres."""
        self._move(line, -1, "b")

    def _turn(self, line, sign, name):
        words = _args(line, 1, 2, "%s DEG [SPEED_DEG_S]   e.g. '%s 90'" % (name, name))
        angle = _int(words[0], "the angle in degrees", "%s 90" % name)
        speed = _int(words[1], "the speed in deg/s", "%s 90 60" % name) if len(words) > 1 \
            else self.turn_speed_deg_s
        if angle < 0:
            raise UsageError("the angle must be positive (use %s for the other way)" % (
                "r" if name == "l" else "l"))
        self.session.turn(sign * angle, speed)
        self.say("ok")

    def do_l(self, line):
        """l DEG [SPEED_DEG_S]: turn left (counter-clockwise) by DEG degrees."""
        self._turn(line, 1, "l")

    def do_r(self, line):
        """r DEG [SPEED_DEG_S]: turn right (clockwise) by DEG degrees."""
        self._turn(line, -1, "r")

    def do_goto(self, line):
        """goto SETPOINT [SPEED_MM_S]: turn, then drive to one of LF L LB F B RF R RB."""
        words = _args(line, 1, 2, "goto SETPOINT [SPEED_MM_S]   e.g. 'goto LF' (one of %s)"
                      % " ".join(m.SETPOINTS))
        name = words[0].upper()
        if name not in m.SETPOINTS:
            raise UsageError("no setpoint %r: use one of %s" % (words[0], " ".join(m.SETPOINTS)))
        speed = _int(words[1], "the speed in mm/s", "goto LF 150") if len(words) > 1 \
            else self.speed_mm_s
        self.session.goto(name, speed)
        self.say("ok")

    def complete_goto(self, text, line, begidx, endidx):
        return [s for s in m.SETPOINTS if s.startswith(text.upper())]

    def do_drive(self, line):
        """drive LEFT_PWM RIGHT_PWM [MS]: open-loop PWM (-255..255), for MS ms (0 = until stop)."""
        words = _args(line, 2, 3, "drive LEFT_PWM RIGHT_PWM [MS]   e.g. 'drive 120 120 500'")
        left = _int(words[0], "the left PWM", "drive 120 120")
        right = _int(words[1], "the right PWM", "drive 120 120")
        duration = _int(words[2], "the duration in ms", "drive 120 120 500") if len(words) > 2 else 0
        self.session.drive(left, right, duration)
        self.say("ok")

    def do_check(self, line):
        """check [left|right] [PWM]: bring-up, the robot on blocks: drive each wheel alone for 1 s and say what its encoders counted."""
        usage = "check [left|right] [PWM]   e.g. 'check' or 'check left 180'"
        words = _args(line, 0, 2, usage)
        wheels = ("left", "right")
        pwm = wheel_check.CHECK_PWM
        for word in words:
            if word.lower() in ("left", "right"):
                wheels = (word.lower(),)
            else:
                pwm = _int(word, "the PWM", "check left 180")
                if not 1 <= pwm <= 255:
                    raise UsageError("the PWM must be within 1..255 (a forward drive), got %d"
                                     % pwm)
        for wheel in wheels:
            count = wheel_check.count_wheel(self.session, wheel, self.clock, pwm)
            for text in wheel_check.verdict(count):
                self.say(text)

    def do_stop(self, line):
        """stop: emergency stop, in any state."""
        _args(line, 0, 0, "stop")
        self.session.stop()
        self.say("ok")

    def do_clear(self, line):
        """clear: reset odometry and counters; leaves DISCONNECTED."""
        _args(line, 0, 0, "clear")
        self.session.clear()
        self.say("ok")

    def do_wait(self, line):
        """wait [TIMEOUT_S]: wait until the robot is no longer moving (default 30 s)."""
        words = _args(line, 0, 1, "wait [TIMEOUT_S]")
        timeout_s = _seconds(words[0], "the timeout", "wait 10") if words else 30.0
        deadline = self.clock.monotonic() + timeout_s
        while True:
            status = self.session.status()
            state = status["state_name"]
            if status["state"] not in m.MOTION_STATES:
                self.say(state)
                if status["state"] == m.STATE_STOPPED and status["last_error"] == m.ERR_STALLED:
                    raise MotionStalled(status)
                return
            if self.clock.monotonic() >= deadline:
                raise LinkTimeout("still %s after %.1f s" % (state, timeout_s))
            self.clock.sleep(0.05)

    def do_sleep(self, line):
        """sleep S: pause the script for S seconds."""
        words = _args(line, 1, 1, "sleep S")
        self.clock.sleep(_seconds(words[0], "sleep", "sleep 0.5"))
