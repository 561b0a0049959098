"""A physics-free drive for the stand-in peer: wheels do exactly what they
are told, at exactly the commanded speed. It gives the protocol's state
machine something to run (motions that take time, encoders that count,
odometry that moves) until the twin and the firmware exist.

slip_ticks_per_s makes the right encoder lose that many ticks per second
during autopilot motions: the seed's encoder discrepancy (Ch. 2.4), which
is how tests drive the autopilot into DISCONNECTED.

update() is a control step: after a motion has started it allocates
nothing under MicroPython (tests/test_protocol_link_state.py measures it
with gc.mem_alloc()). The motion lives in preallocated attributes, and the
step uses integers only: wheel speeds in um/s, distances in nm (1 um/s for
1 ms is 1 nm), ticks from whole-number division with no carried fraction.
Floats appear only where a motion starts (a turn's arc and wheel speed) and
in the odometry, which is computed when it is read (x_mm, y_mm,
heading_rad): each motion drives the wheels at a constant ratio, so its
path is an exact arc (or a line) given by its two tick counts, and the pose
is folded into floats when the next motion starts.
"""
import math

# Open loop: 1 mm/s per PWM count above the deadband (an arbitrary, linear motor).
OPEN_LOOP_MM_S_PER_PWM = 1
NONE = -1  # no path length / no end time


def _div(a, b):
    """a / b truncated toward zero (b > 0), on integers."""
    q = (a if a >= 0 else -a) // b
    return q if a >= 0 else -q


class IdealDrive:
    def __init__(self, slip_ticks_per_s=0):
        self.slip_ticks_per_s = slip_ticks_per_s
        self._slip_mtps = int(slip_ticks_per_s * 1000)  # milli-ticks per second
        self._active = False
        self._left_um_s = self._right_um_s = self._peak_um_s = 0
        self._path_nm = NONE
        self._done_nm = 0
        self._end_ms = NONE
        self._elapsed_ms = 0
        self._slips = False
        self._start_left = self._start_right = 0
        self.configure(65000, 140000, 192, 30)
        self.clear()

    def configure(self, wheel_diameter_um, track_um, ticks_per_rev, pwm_deadband):
        self.wheel_diameter_um = wheel_diameter_um
        self.track_um = track_um
        self.ticks_per_rev = ticks_per_rev
        self.pwm_deadband = pwm_deadband
        self._circumference_nm = int(round(math.pi * wheel_diameter_um * 1000))

    def clear(self):
        self.left_ticks = 0
        self.right_ticks = 0
        self.left_speed_tps = 0
        self.right_speed_tps = 0
        self.left_pwm = 0
        self.right_pwm = 0
        self._x_mm = 0.0
        self._y_mm = 0.0
        self._heading_rad = 0.0
        self._seg_left = 0
        self._seg_right = 0
        self._start_left = self._start_right = 0
        self._done_nm = 0
        self._elapsed_ms = 0
        self._last_ms = None

    def ticks_for_mm(self, distance_mm):
        return distance_mm * self.ticks_per_rev * 1000.0 / (math.pi * self.wheel_diameter_um)

    def mm_for_ticks(self, ticks):
        return ticks * math.pi * self.wheel_diameter_um / (1000.0 * self.ticks_per_rev)

    # -- odometry: read-time only -----------------------------------------
    def _pose(self):
        left_mm = self.mm_for_ticks(self.left_ticks - self._seg_left)
        right_mm = self.mm_for_ticks(self.right_ticks - self._seg_right)
        turn = (right_mm - left_mm) * 1000.0 / self.track_um
        centre_mm = (left_mm + right_mm) / 2.0
        h0 = self._heading_rad
        if abs(turn) < 1e-9:
            return (self._x_mm + centre_mm * math.cos(h0),
                    self._y_mm + centre_mm * math.sin(h0), h0)
        radius = centre_mm / turn
        return (self._x_mm + radius * (math.sin(h0 + turn) - math.sin(h0)),
                self._y_mm - radius * (math.cos(h0 + turn) - math.cos(h0)), h0 + turn)

    def _fold_pose(self):
        self._x_mm, self._y_mm, self._heading_rad = self._pose()
        self._seg_left = self.left_ticks
        self._seg_right = self.right_ticks

    @property
    def x_mm(self):
        return self._pose()[0]

    @property
    def y_mm(self):
        return self._pose()[1]

    @property
    def heading_rad(self):
        return self._pose()[2]

    # -- motions: each sets per-wheel speeds (um/s) and an end -------------
    def start_move(self, distance_mm, speed_mm_s, now_ms):
        sign = 1 if distance_mm >= 0 else -1
        um_s = sign * speed_mm_s * 1000
        self._start(um_s, um_s, abs(distance_mm) * 1000000, now_ms, True, NONE)

    def start_turn(self, angle_deg, speed_deg_s, now_ms):
        # Positive angles turn left (counter-clockwise): the left wheel backs.
        sign = 1 if angle_deg >= 0 else -1
        half_track_um = self.track_um / 2.0
        wheel_um_s = int(round(speed_deg_s * math.pi / 180.0 * half_track_um))
        arc_nm = int(round(abs(angle_deg) * math.pi / 180.0 * half_track_um * 1000))
        self._start(-sign * wheel_um_s, sign * wheel_um_s, arc_nm, now_ms, True, NONE)

    def start_open_loop(self, left_pwm, right_pwm, duration_ms, now_ms):
        left = self._open_loop_speed(left_pwm) * 1000
        right = self._open_loop_speed(right_pwm) * 1000
        self._start(left, right, NONE, now_ms, False,
                    now_ms + duration_ms if duration_ms else NONE)
        self.left_pwm = left_pwm
        self.right_pwm = right_pwm

    def stop(self):
        self._active = False
        self.left_pwm = self.right_pwm = 0
        self.left_speed_tps = self.right_speed_tps = 0

    @property
    def moving(self):
        return self._active

    def _open_loop_speed(self, pwm):
        magnitude = abs(pwm) - self.pwm_deadband
        if magnitude <= 0:
            return 0
        return magnitude * OPEN_LOOP_MM_S_PER_PWM * (1 if pwm > 0 else -1)

    def _start(self, left_um_s, right_um_s, path_nm, now_ms, slips, end_ms):
        self._fold_pose()
        self._active = True
        self._left_um_s = left_um_s
        self._right_um_s = right_um_s
        self._peak_um_s = max(abs(left_um_s), abs(right_um_s))
        self._path_nm = path_nm
        self._done_nm = 0
        self._end_ms = end_ms
        self._elapsed_ms = 0
        self._slips = slips and self._slip_mtps != 0
        self._start_left = self.left_ticks
        self._start_right = self.right_ticks
        self._last_ms = now_ms
        circumference = self._circumference_nm
        self.left_speed_tps = _div(left_um_s * 1000 * self.ticks_per_rev, circumference)
        self.right_speed_tps = _div(right_um_s * 1000 * self.ticks_per_rev, circumference)
        if self._slips:
            slip_tps = self._slip_mtps // 1000
            self.right_speed_tps += -slip_tps if right_um_s >= 0 else slip_tps
        peak_mm_s = self._peak_um_s // 1000
        pwm = min(255, self.pwm_deadband + peak_mm_s // OPEN_LOOP_MM_S_PER_PWM) \
            if self._peak_um_s else 0
        self.left_pwm = pwm if left_um_s >= 0 else -pwm
        self.right_pwm = pwm if right_um_s >= 0 else -pwm

    def update(self, now_ms):
        """Advances to now_ms; True when the current motion has just ended."""
        if not self._active:
            self._last_ms = now_ms
            return False
        dt_ms = now_ms - self._last_ms
        self._last_ms = now_ms
        if dt_ms <= 0:
            return False
        peak = self._peak_um_s
        step_nm = peak * dt_ms
        finished = False
        path = self._path_nm
        if path != NONE and self._done_nm + step_nm >= path:
            step_nm = path - self._done_nm
            finished = True
        if self._end_ms != NONE and now_ms >= self._end_ms:
            finished = True
        self._done_nm += step_nm
        self._elapsed_ms += dt_ms
        if peak:
            done = self._done_nm
            tpr = self.ticks_per_rev
            circumference = self._circumference_nm
            # each wheel has gone done * (its speed / the faster one's)
            left = _div(_div(done * self._left_um_s, peak) * tpr, circumference)
            right = _div(_div(done * self._right_um_s, peak) * tpr, circumference)
            if self._slips:
                lost = self._slip_mtps * self._elapsed_ms // 1000000
                right = right - lost if self._right_um_s >= 0 else right + lost
            self.left_ticks = self._start_left + left
            self.right_ticks = self._start_right + right
        if finished:
            self.stop()
        return finished
