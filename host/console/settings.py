"""The console's queries and settings: ping, status, save, push, stats,
version, gains, params, telemetry, color (a mixin of Console)."""

import asyncio
import math
import time

from shared.protocol import messages as m

from host.console.args import UsageError, _args, _int
from host.link.gains import GAIN_NAMES, parse_switch


class SettingsCommands:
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
