"""A physics-free drive for the stand-in peer: wheels do exactly what they
are told, at exactly the commanded speed. It gives the protocol's state
machine something to run (motions that take time, encoders that count,
odometry that moves) until the twin and the firmware exist.

slip_ticks_per_s makes the right encoder lose that many ticks per second
during autopilot motions: the seed's encoder discrepancy (Ch. 2.4), which
is how tests drive the autopilot into DISCONNECTED.
"""
import math

# Open loop: 1 mm/s per PWM count above the deadband (an arbitrary, linear motor).
OPEN_LOOP_MM_S_PER_PWM = 1


class IdealDrive:
    def __init__(self, slip_ticks_per_s=0):
        self.slip_ticks_per_s = slip_ticks_per_s
        self.wheel_diameter_um = 65000
        self.track_um = 140000
        self.ticks_per_rev = 192
        self.pwm_deadband = 30
        self.clear()
        self._motion = None

    def configure(self, wheel_diameter_um, track_um, ticks_per_rev, pwm_deadband):
        self.wheel_diameter_um = wheel_diameter_um
        self.track_um = track_um
        self.ticks_per_rev = ticks_per_rev
        self.pwm_deadband = pwm_deadband

    def clear(self):
        self.left_ticks = 0
        self.right_ticks = 0
        self.left_speed_tps = 0
        self.right_speed_tps = 0
        self.left_pwm = 0
        self.right_pwm = 0
        self.x_mm = 0.0
        self.y_mm = 0.0
        self.heading_rad = 0.0
        self._last_ms = None

    def ticks_for_mm(self, distance_mm):
        return distance_mm * self.ticks_per_rev * 1000.0 / (math.pi * self.wheel_diameter_um)

    def mm_for_ticks(self, ticks):
        return ticks * math.pi * self.wheel_diameter_um / (1000.0 * self.ticks_per_rev)

    # -- motions: each sets per-wheel speeds (mm/s) and an end ------------
    def start_move(self, distance_mm, speed_mm_s, now_ms):
        sign = 1 if distance_mm >= 0 else -1
        self._start(sign * speed_mm_s, sign * speed_mm_s, abs(distance_mm), now_ms, True)

    def start_turn(self, angle_deg, speed_deg_s, now_ms):
        # Positive angles turn left (counter-clockwise): the left wheel backs.
        sign = 1 if angle_deg >= 0 else -1
        half_track_mm = self.track_um / 2000.0
        wheel_mm_s = speed_deg_s * math.pi / 180.0 * half_track_mm
        arc_mm = abs(angle_deg) * math.pi / 180.0 * half_track_mm
        self._start(-sign * wheel_mm_s, sign * wheel_mm_s, arc_mm, now_ms, True)

    def start_open_loop(self, left_pwm, right_pwm, duration_ms, now_ms):
        left = self._open_loop_speed(left_pwm)
        right = self._open_loop_speed(right_pwm)
        self._start(left, right, None, now_ms, False, duration_ms or None)
        self.left_pwm = left_pwm
        self.right_pwm = right_pwm

    def stop(self):
        self._motion = None
        self.left_pwm = self.right_pwm = 0
        self.left_speed_tps = self.right_speed_tps = 0

    @property
    def moving(self):
        return self._motion is not None

    def _open_loop_speed(self, pwm):
        magnitude = abs(pwm) - self.pwm_deadband
        if magnitude <= 0:
            return 0
        return magnitude * OPEN_LOOP_MM_S_PER_PWM * (1 if pwm > 0 else -1)

    def _start(self, left_mm_s, right_mm_s, path_mm, now_ms, slips, duration_ms=None):
        self._motion = {
            "left_mm_s": left_mm_s, "right_mm_s": right_mm_s, "path_mm": path_mm,
            "done_mm": 0.0, "end_ms": None if duration_ms is None else now_ms + duration_ms,
            "slips": slips,
        }
        self._last_ms = now_ms
        peak = max(abs(left_mm_s), abs(right_mm_s))
        pwm = min(255, self.pwm_deadband + int(peak // OPEN_LOOP_MM_S_PER_PWM)) if peak else 0
        self.left_pwm = pwm if left_mm_s >= 0 else -pwm
        self.right_pwm = pwm if right_mm_s >= 0 else -pwm

    def update(self, now_ms):
        """Advances to now_ms; True when the current motion has just ended."""
        motion = self._motion
        if motion is None:
            self._last_ms = now_ms
            return False
        dt_ms = now_ms - (self._last_ms if self._last_ms is not None else now_ms)
        self._last_ms = now_ms
        if dt_ms <= 0:
            return False
        left_mm_s = motion["left_mm_s"]
        right_mm_s = motion["right_mm_s"]
        step_mm = max(abs(left_mm_s), abs(right_mm_s)) * dt_ms / 1000.0
        finished = False
        if motion["path_mm"] is not None and motion["done_mm"] + step_mm >= motion["path_mm"]:
            step_mm = motion["path_mm"] - motion["done_mm"]
            finished = True
        if motion["end_ms"] is not None and now_ms >= motion["end_ms"]:
            finished = True
        peak = max(abs(left_mm_s), abs(right_mm_s)) or 1
        left_mm = step_mm * left_mm_s / peak
        right_mm = step_mm * right_mm_s / peak
        if motion["path_mm"] is None:  # open loop: time-limited only
            left_mm = left_mm_s * dt_ms / 1000.0
            right_mm = right_mm_s * dt_ms / 1000.0
        motion["done_mm"] += step_mm
        left_ticks = self.ticks_for_mm(left_mm)
        right_ticks = self.ticks_for_mm(right_mm)
        if motion["slips"] and self.slip_ticks_per_s:
            lost = self.slip_ticks_per_s * dt_ms / 1000.0
            right_ticks -= lost if right_ticks >= 0 else -lost
        self._advance(left_ticks, right_ticks, dt_ms)
        if finished:
            self.stop()
        return finished

    def _advance(self, left_ticks, right_ticks, dt_ms):
        motion = self._motion
        motion["left_frac"] = motion.get("left_frac", 0.0) + left_ticks
        motion["right_frac"] = motion.get("right_frac", 0.0) + right_ticks
        whole_left = int(motion["left_frac"])
        whole_right = int(motion["right_frac"])
        motion["left_frac"] -= whole_left
        motion["right_frac"] -= whole_right
        self.left_ticks += whole_left
        self.right_ticks += whole_right
        self.left_speed_tps = int(left_ticks * 1000 / dt_ms)
        self.right_speed_tps = int(right_ticks * 1000 / dt_ms)
        left_mm = self.mm_for_ticks(whole_left)
        right_mm = self.mm_for_ticks(whole_right)
        centre_mm = (left_mm + right_mm) / 2.0
        self.heading_rad += (right_mm - left_mm) * 1000.0 / self.track_um
        self.x_mm += centre_mm * math.cos(self.heading_rad)
        self.y_mm += centre_mm * math.sin(self.heading_rad)
