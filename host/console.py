"""`alex console PORT`: the operator's prompt.

Short commands (type `help` for the list): f 200, b 100, l 90, r 90, goto LF,
stop, status, gains, gains set kp_f=8 ..., params, params set track_um=140000,
save, telemetry on 20 / off, clear, wait, ping, drive L R [MS], check (the
wheels' wiring, on blocks), stats, color [N], quit.
A bad line gets one line saying what is wrong and the console goes on; a
NACK prints its error name. --script FILE (or commands piped on stdin) runs
them without a prompt; the exit code is 1 if any line failed. Ctrl-C,
SIGTERM and SIGHUP send STOP (and say whether it was confirmed) before it
exits, and the --record CSV is flushed and closed.
"""
import asyncio
import cmd
import csv
import math
import os
import signal
import sys
import threading
import time

from shared.errors import AlexError, OutputError
from shared.protocol import messages as m

from host import wheel_check
from host.link.errors import MotionStalled
from host.link.gains import GAIN_NAMES, parse_switch
from host.link.session import LinkError, LinkTimeout, NackError, OutOfRange, Session
from host.output_path import check_output_path, make_parents

HISTORY_FILE = os.path.expanduser("~/.alex_console_history")
MAX_SLEEP_S = 3600.0
RECORD_FLUSH_S = 0.25  # the CSV reaches the disk at least this often


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived: stop the robot and leave, like Ctrl-C."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


class UsageError(Exception):
    """A line the console cannot turn into a command."""


def _int(text, what, example):
    try:
        return int(text, 10)
    except (TypeError, ValueError):
        raise UsageError("%s must be a whole number, e.g. '%s'" % (what, example)) from None


def _seconds(text, what, example, low=0.0, high=MAX_SLEEP_S):
    """A finite number of seconds in low..high."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = None
    if value is None or not math.isfinite(value) or not low <= value <= high:
        raise UsageError("%s must be a number of seconds from %g to %g, e.g. '%s'" % (
            what, low, high, example))
    return value


def _args(line, low, high, usage):
    words = line.split()
    if not low <= len(words) <= high:
        raise UsageError("usage: " + usage)
    return words


class Recorder:
    """Telemetry to CSV, one row per sample, header first.

    Made before the link is up, so a bad path is refused before anything
    happens, but the file is opened only by open(), once the link is up: a
    console that cannot connect leaves an existing file as it was. The path
    is checked by the CLI's one rule (host/output_path.py: not the --script
    file, not a directory, a writable place; missing folders are made at
    open). An existing file is never cut down silently: it is refused unless
    mode is "a" (append rows; a header only if the file is empty) or "w" (--force).
    A write error (a full disk) stops the recording, is reported once, and
    makes the console's exit code non-zero."""

    def __init__(self, path, mode=None, script_path=None, on_error=None):
        self.path = path
        self.mode = mode
        self.on_error = on_error
        self.error = None
        self.file = None
        self.lock = threading.Lock()
        self.rows = 0
        self.columns = ["host_time_s", "seq"] + list(m.BY_NAME["TELEMETRY"].field_names)
        self._check(script_path)

    def _fail(self, why):
        raise AlexError("cannot write the record file %s: %s" % (self.path, why))

    def _check(self, script_path):
        check_output_path(self.path, "--record", inputs=[("--script", script_path)],
                          force=self.mode is not None, label="the record file",
                          example="run.csv", force_hint=(
                              "it exists and would be overwritten: pass --append to add rows "
                              "to it, --force to replace it, or choose another name"))

    def open(self):
        mode = self.mode or "w"
        make_parents(self.path, "--record", label="the record file")
        try:
            self.file = open(self.path, mode, newline="")
        except OSError as error:
            self._fail("%s (check the directory exists and is writable)"
                       % (error.strerror or error))
        try:
            if mode == "w" or self.file.tell() == 0:
                csv.writer(self.file).writerow(self.columns)
            self.file.flush()  # the header is on disk before the first sample
        except OSError as error:
            try:
                self.file.close()
            except OSError:
                pass
            self._fail(error.strerror or str(error))
        self.writer = csv.writer(self.file)
        self._flushed = time.monotonic()

    def _write_failed(self, error):
        """Called with the lock held."""
        self.error = "recording stopped: cannot write %s (%s); %d row(s) recorded" % (
            self.path, error.strerror or error, self.rows)
        try:
            self.file.close()
        except OSError:
            pass
        if self.on_error:
            self.on_error(self.error)

    def __call__(self, sample):
        with self.lock:
            if self.file is None or self.file.closed:
                return
            try:
                self.writer.writerow(["%.6f" % sample["host_time_s"]] +
                                     [sample[c] for c in self.columns[1:]])
                self.rows += 1
                now = time.monotonic()
                if now - self._flushed >= RECORD_FLUSH_S:
                    self.file.flush()
                    self._flushed = now
            except OSError as error:
                self._write_failed(error)

    def close(self):
        with self.lock:
            if self.file is not None and not self.file.closed:
                try:
                    self.file.close()
                except OSError as error:
                    self._write_failed(error)


class Console(cmd.Cmd):
    intro = "ALEX console: type help for the commands, Ctrl-D to quit, Ctrl-C stops the robot."
    prompt = "alex> "

    def __init__(self, session, speed_mm_s=150, turn_speed_deg_s=90, echo=False,
                 stdin=None, stdout=None, color_service_factory=None, clock=time):
        super().__init__(stdin=stdin, stdout=stdout)
        self.session = session
        # monotonic() and sleep() for `wait` and `sleep`: the time module, or
        # the twin's simulated time (host/sim/sim_port.py SimClock).
        self.clock = clock
        # The colour sensor is on the Pi, not behind the serial link: its
        # service is opened on the first `color` command, so a console without
        # a sensor works until someone asks for a colour.
        self.color_service_factory = color_service_factory
        self.color_service = None
        self.speed_mm_s = speed_mm_s
        self.turn_speed_deg_s = turn_speed_deg_s
        self.echo = echo
        self.failures = 0
        self.last_sample = None
        if stdin is not None:
            self.use_rawinput = False

    # -- plumbing -----------------------------------------------------------
    def say(self, text):
        self.stdout.write(text + "\n")
        self.stdout.flush()

    def fail(self, text):
        self.failures += 1
        self.stdout.flush()
        sys.stderr.write(text + "\n")
        sys.stderr.flush()

    def precmd(self, line):
        stripped = line.strip()
        at_end = stripped == "EOF" and getattr(self.stdin, "at_end", True)
        if self.echo and stripped and not at_end and not stripped.startswith("#"):
            self.say("> " + stripped)
        return line

    def onecmd(self, line):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            return False
        try:
            return super().onecmd(stripped)
        except UsageError as error:
            return self.usage_error("%s: %s" % (stripped.split()[0], error))
        except NackError as error:
            self.fail(str(error))
        except LinkTimeout as error:
            self.fail("timeout: %s" % error)
        except OutOfRange as error:
            self.fail("out of range: %s" % error)
        except LinkError as error:
            self.fail("link: %s" % error)
        except OutputError:
            raise                   # stdout is gone: nothing more can be said there
        except AlexError as error:
            self.fail("%s: %s" % (stripped.split()[0], error))
        return False

    def usage_error(self, message):
        """A line that is not a command; returns True to end the session."""
        self.fail(message)
        return False

    def emptyline(self):
        return False

    def default(self, line):
        word = line.split()[0]
        return self.usage_error("unknown command %r: type help for the list" % word)

    def do_EOF(self, line):
        if not self.use_rawinput and not getattr(self.stdin, "at_end", True):
            # the word EOF written in a script, not its end: a mistyped line
            self.fail("unknown command 'EOF': type help for the list (a script ends at its "
                      "last line; use quit to end it early)")
            return False
        if self.use_rawinput:
            self.say("")
        return True

    def do_quit(self, line):
        """quit: leave the console (the robot is stopped)."""
        return True

    do_exit = do_quit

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

    # -- queries and settings ------------------------------------------------
    def do_ping(self, line):
        """ping: round trip to the robot."""
        _args(line, 0, 0, "ping")
        start = time.perf_counter()
        self.session.ping()
        self.say("pong in %.1f ms" % ((time.perf_counter() - start) * 1000))

    def do_status(self, line):
        """status: state, encoders, odometry, last error, link statistics, settings at boot."""
        _args(line, 0, 0, "status")
        s = self.session.status()
        self.say("state %s  last_error %s  ticks L %d R %d  odometry x %d mm y %d mm "
                 "heading %.1f deg  uptime %.1f s" % (
                     s["state_name"], s["last_error_name"], s["left_ticks"], s["right_ticks"],
                     s["x_mm"], s["y_mm"], s["heading_mdeg"] / 1000.0, s["uptime_ms"] / 1000.0))
        self.say("robot link: frames %d  crc errors %d  other errors %d  nacks %d  "
                 "duplicates %d  telemetry %d Hz  watchdog stops %d" % (
                     s["frames_ok"], s["crc_errors"], s["other_errors"], s["nacks_sent"],
                     s["duplicates"], s["telemetry_rate_hz"], s["watchdog_stops"]))
        self.say("settings at boot: %s" % s["settings_name"])

    def do_save(self, line):
        """save: store the gains and parameters in use in the EEPROM: the robot boots on them."""
        _args(line, 0, 0, "save")
        self.session.save()
        self.say("saved: the robot boots on these gains and parameters")

    def do_push(self, line):
        """push: send this console's gains and parameters to the robot (after a reconnect met another robot, nothing was pushed)."""
        _args(line, 0, 0, "push")
        pushed = self.session.push_settings()
        self.say("pushed %s" % (" and ".join(pushed) if pushed else
                                "nothing: this console has set no gains or parameters"))

    def do_stats(self, line):
        """stats: the host side's link statistics."""
        _args(line, 0, 0, "stats")
        st = self.session.link_stats()
        self.say("host link: sent %d  retries %d  timeouts %d  nacks %d  crc errors %d  "
                 "resyncs %d  telemetry %d  lost telemetry %d  reconnects %d  resets %d" % (
                     st["sent"], st["retries"], st["timeouts"], st["nacks"], st["crc_errors"],
                     st["resyncs"], st["telemetry"], st["lost_telemetry"], st["reconnects"],
                     st["resets_detected"]))

    def do_version(self, line):
        """version: what the robot said at HELLO."""
        _args(line, 0, 0, "version")
        v = self.session.version
        caps = [name for bit, name in sorted(m.CAPABILITY_NAMES.items()) if v["capabilities"] & bit]
        self.say("protocol %d  build 0x%08X  capabilities %s  max frame %d bytes" % (
            v["protocol_version"], v["build_id"], ",".join(caps) or "-", v["max_frame_bytes"]))

    def do_gains(self, line):
        """gains | gains set NAME=VALUE ...: show or change PID and fuzzy gains."""
        words = line.split()
        if not words:
            self._show_gains(self.session.gains())
            return
        if words[0] != "set" or len(words) < 2:
            raise UsageError("usage: gains | gains set kp_f=8 ki_f=0.001 ... (names: %s)"
                             % " ".join(GAIN_NAMES))
        changes = {}
        for word in words[1:]:
            name, _, text = word.partition("=")
            if name not in GAIN_NAMES:
                raise UsageError("unknown gain %r: known are %s" % (name, " ".join(GAIN_NAMES)))
            if name == "fuzzy":
                changes[name] = parse_switch(text)
                if changes[name] is None:
                    raise UsageError("fuzzy takes on or off, e.g. 'gains set fuzzy=on'")
                continue
            try:
                value = float(text)
            except ValueError:
                raise UsageError("%s needs a number, e.g. '%s=8'" % (name, name)) from None
            if not math.isfinite(value):
                raise UsageError("%s needs a finite number, e.g. '%s=8' (got %s)" % (
                    name, name, text))
            changes[name] = value
        self._show_gains(self.session.set_gains(**changes))

    def complete_gains(self, text, line, begidx, endidx):
        if len(line.split()) <= 1 or (len(line.split()) == 2 and not line.endswith(" ")):
            return [w for w in ("set",) if w.startswith(text)]
        return [n + "=" for n in GAIN_NAMES if n.startswith(text)]

    def _show_gains(self, g):
        self.say("forward  kp_f %g  ki_f %g  kd_f %g" % (g["kp_f"], g["ki_f"], g["kd_f"]))
        self.say("steering kp_a %g  ki_a %g  kd_a %g" % (g["kp_a"], g["ki_a"], g["kd_a"]))
        self.say("fuzzy %s  ke %g  kec %g  kp_scale %g  ki_scale %g  kd_scale %g" % (
            "on" if g["fuzzy"] else "off", g["ke"], g["kec"], g["kp_scale"], g["ki_scale"],
            g["kd_scale"]))

    def do_params(self, line):
        """params | params set NAME=VALUE ...: show or change the robot's parameters."""
        words = line.split()
        names = m.BY_NAME["SET_PARAMS"].field_names
        if not words:
            p = self.session.params()
            self.say("  ".join("%s %d" % (n, p[n]) for n in names))
            return
        if words[0] != "set" or len(words) < 2:
            raise UsageError("usage: params | params set track_um=140000 ... (names: %s)"
                             % " ".join(names))
        changes = {}
        for word in words[1:]:
            name, _, text = word.partition("=")
            if name not in names:
                raise UsageError("unknown parameter %r: known are %s" % (name, " ".join(names)))
            changes[name] = _int(text, name, "%s=100" % name)
        p = self.session.set_params(**changes)
        self.say("  ".join("%s %d" % (n, p[n]) for n in names))

    def complete_params(self, text, line, begidx, endidx):
        return [n + "=" for n in m.BY_NAME["SET_PARAMS"].field_names if n.startswith(text)]

    def do_telemetry(self, line):
        """telemetry on HZ | telemetry off | telemetry: stream, stop, or show the latest sample."""
        words = line.split()
        if not words:
            samples = self.session.drain_telemetry()
            if samples:
                self.last_sample = samples[-1]
            if self.last_sample is None:
                self.say("no telemetry yet (telemetry on 20)")
            else:
                s = self.last_sample
                self.say("seq %d  t %d ms  state %s  ticks L %d R %d  speed L %d R %d tps  "
                         "pwm L %d R %d  kp %g ki %g kd %g" % (
                             s["seq"], s["time_ms"], m.STATE_NAMES.get(s["state"], s["state"]),
                             s["left_ticks"], s["right_ticks"], s["left_speed_tps"],
                             s["right_speed_tps"], s["left_pwm"], s["right_pwm"],
                             s["kp_q16"] / 65536.0, s["ki_q16"] / 65536.0, s["kd_q16"] / 65536.0))
            return
        if words[0] == "off" and len(words) == 1:
            self.session.set_telemetry(0)
            self.say("ok")
            return
        if words[0] == "on" and len(words) == 2:
            rate = _int(words[1], "the rate in Hz", "telemetry on 20")
            if rate <= 0:
                raise UsageError("the rate must be at least 1 Hz (telemetry off stops it)")
            self.session.set_telemetry(rate)
            self.say("ok")
            return
        raise UsageError("usage: telemetry on HZ | telemetry off | telemetry")

    def complete_telemetry(self, text, line, begidx, endidx):
        return [w for w in ("on", "off") if w.startswith(text)]

    # -- colour sensor (on the Pi, device/color_service.py) -------------------
    def do_color(self, line):
        """color [N]: read the TCS3200 N times (default 1) and classify each reading."""
        words = _args(line, 0, 1, "color [COUNT]")
        count = _int(words[0], "COUNT", "color 3") if words else 1
        if not 1 <= count <= 100:
            raise UsageError("COUNT must be 1..100, got %d" % count)
        if self.color_service is None:
            if self.color_service_factory is None:
                raise UsageError("no colour sensor configured for this console")
            self.color_service = self.color_service_factory()
        for _ in range(count):
            result = asyncio.run(self.color_service.read())
            if result.error:
                self.fail("color: %s" % result.error)
                continue
            ranked = sorted(result.memberships.items(), key=lambda kv: -kv[1])[:3]
            self.say("color %s  confidence %.2f  (%s)" % (
                result.color, result.confidence,
                ", ".join("%s %.2f" % kv for kv in ranked)))


SIGNAL_EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}
if hasattr(signal, "SIGHUP"):
    SIGNAL_EXIT[signal.SIGHUP] = 129


def _note(text):
    print("note: %s" % text, file=sys.stderr, flush=True)


def run_console(args):
    script = None
    if args.script:
        if args.script == "-":
            script = BoundedLines(_lenient(sys.stdin), "stdin")
        else:
            try:
                # A byte that is not UTF-8 becomes U+FFFD: that line then gets
                # the usual one-line error and the script goes on.
                script = open(args.script, encoding="utf-8", errors="replace")
                script = BoundedLines(script, args.script)
            except OSError as error:
                raise AlexError("cannot read the script %s: %s" % (
                    args.script, error.strerror or error)) from None
    elif not sys.stdin.isatty():
        script = BoundedLines(_lenient(sys.stdin), "stdin")
    recorder = None
    session = None
    previous = {}
    signalled = True  # until _run returns normally: then the old handlers come back
    try:
        if args.record:
            recorder = Recorder(args.record, mode=_record_mode(args), script_path=args.script,
                                on_error=_note)
        session = Session(args.port, baudrate=args.baud, timeout_s=args.timeout,
                          retries=args.retries, boot_wait_s=args.boot_wait,
                          on_telemetry=recorder, on_event=_note)
        previous = _install_signal_handlers()
        code = _run(args, session, script, recorder)
        if code not in SIGNAL_EXIT.values():
            signalled = False
        if recorder:
            recorder.close()
            if recorder.error and code == 0:
                code = 1
        return code
    except Terminated as stop:
        # A signal before the console ran (while connecting): nothing moves yet.
        print("\n%s before the console started" % _signal_name(stop.signum), file=sys.stderr)
        return SIGNAL_EXIT.get(stop.signum, 1)
    finally:
        _ignore_signals()  # closing must not be cut short by a second signal
        if session is not None:
            session.close()
        if recorder:
            recorder.close()
        if script is not None and not script.is_stdin:
            script.close()
        # After a signal the process is on its way out: a second Ctrl-C or
        # SIGTERM must not kill it mid-exit, so the handlers stay ignored.
        for signum, handler in (previous.items() if not signalled else ()):
            try:
                signal.signal(signum, handler)
            except (ValueError, OSError):
                pass


def _record_mode(args):
    if getattr(args, "force", False) and getattr(args, "append", False):
        raise AlexError("--append and --force contradict each other: choose one")
    if getattr(args, "append", False):
        return "a"
    return "w" if getattr(args, "force", False) else None


def _run(args, session, script, recorder=None):
    session.open()
    if recorder:
        recorder.open()     # only now: a console that cannot connect leaves the file alone
    console = Console(session, speed_mm_s=args.speed, turn_speed_deg_s=args.turn_speed,
                      echo=script is not None, stdin=script,
                      color_service_factory=lambda: _open_color_service(args))
    signum = None
    history = None
    try:
        if script is None:
            history = _load_history()
            console.cmdloop()
        else:
            console.prompt = ""
            console.cmdloop(intro="")
    except KeyboardInterrupt:
        _ignore_signals()  # first: a second signal must not cut the STOP short
        signum = signal.SIGINT
    except Terminated as stop:
        _ignore_signals()
        signum = stop.signum
    finally:
        if history:
            history()
    if signum is None:
        return 1 if console.failures else 0
    _ignore_signals()
    what = "interrupted" if signum == signal.SIGINT else _signal_name(signum)
    try:
        session.request("STOP", retries=2, timeout_s=0.25)
        print("\n%s: STOP sent and acknowledged" % what, file=sys.stderr, flush=True)
    except LinkError as error:
        print("\n%s: STOP could not be confirmed (%s): the robot may still be moving "
              "until its watchdog stops it" % (what, error), file=sys.stderr, flush=True)
    return SIGNAL_EXIT.get(signum, 1)


def _signal_name(signum):
    try:
        return signal.Signals(signum).name
    except ValueError:
        return "signal %d" % signum


def _raise_terminated(signum, frame):
    raise Terminated(signum)


def _install_signal_handlers():
    """SIGTERM and SIGHUP end the console as Ctrl-C does (STOP first)."""
    previous = {}
    if threading.current_thread() is not threading.main_thread():
        return previous
    previous[signal.SIGINT] = signal.getsignal(signal.SIGINT)  # restored after closing
    for name in ("SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None:
            previous[signum] = signal.signal(signum, _raise_terminated)
    return previous


def _ignore_signals():
    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGINT) is None:  # not installed from Python: leave it
        return
    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        signum = getattr(signal, name, None)
        if signum is not None:
            signal.signal(signum, signal.SIG_IGN)


MAX_SCRIPT_LINE = 4096


class BoundedLines:
    """A script's lines, each at most MAX_SCRIPT_LINE characters: a file with
    no newline (/dev/zero, a binary) ends the console with one clear error
    instead of growing one line without limit."""

    def __init__(self, stream, name):
        self.stream = stream
        self.name = name
        self.is_stdin = stream is sys.stdin
        self.line_number = 0
        self.at_end = False     # cmd.Cmd turns the end into the line 'EOF': tell them apart

    def readline(self):
        line = self.stream.readline(MAX_SCRIPT_LINE + 1)
        self.at_end = not line
        self.line_number += 1
        if len(line) > MAX_SCRIPT_LINE:
            raise AlexError("script %s: line %d is longer than %d characters: is it a text file "
                            "of console commands?" % (self.name, self.line_number, MAX_SCRIPT_LINE))
        return line

    def close(self):
        self.stream.close()


def _lenient(stream):
    """stdin that turns bytes that are not UTF-8 into U+FFFD instead of raising."""
    try:
        stream.reconfigure(errors="replace")
    except (AttributeError, ValueError, OSError):
        pass
    return stream


def _open_color_service(args):
    from device.color_service import make_color_service
    service, _sim = make_color_service(hal_name=getattr(args, "color_hal", None),
                                       calibration_path=getattr(args, "calibration", None))
    return service


def _load_history():
    try:
        import readline
    except ImportError:
        return None
    try:
        readline.read_history_file(HISTORY_FILE)
    except OSError:
        pass
    readline.set_history_length(1000)

    def save():
        try:
            readline.write_history_file(HISTORY_FILE)
        except OSError:
            pass
    return save
