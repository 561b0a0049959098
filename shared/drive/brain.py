"""DriveBrain: the seed's autopilot (Ch. 2.3-2.4) on encoder counts.

One tick per control period (CONTROL_PERIOD_MS): tick(now_ms, left_ticks,
right_ticks) reads the two encoder counts and leaves left_pwm, right_pwm and
state. Commands (start_move, start_turn, ...) arrive between ticks.

A motion is a reference, from a trapezoidal profile, of how far each wheel
should have gone (its progress, in ticks, signed so that both wheels
progress positively: a left turn backs the left wheel). Two decoupled
controllers (seed §2.3.1-2.3.2): the forward gains drive straight motions,
the steering gains turns on the spot. Two loop structures:
  single     the seed's: one loop on the left encoder, both wheels driven alike;
  per_wheel  one loop per wheel, both against the same reference, so a wheel
             that lags (a bump, a hill under it) gets more drive on its own.
During a motion the autopilot disconnects (motors 0, state DISCONNECTED
until clear()) when the two wheels' progress differs by more than
disconnect_limit_ticks (seed §2.4). A motion ends when the reference has
arrived and every controlled wheel has stayed within settle_ticks of the
target for settle_ms, or settle_timeout_ms after the reference arrived.

tick() uses integers only and allocates nothing once running (tested under
MicroPython); configuration and command methods may allocate.
"""
from shared.drive import config
from shared.drive.controllers import WheelController
from shared.drive.geometry import DriveFactors
from shared.drive.motor_output import MotorOutput
from shared.drive.odometry import Odometry
from shared.drive.profile import FRACTION_BITS, TrapezoidProfile
from shared.errors import ConfigError
from shared.fixed import shr_round
from shared.protocol.messages import (MOTION_STATES, STATE_DISCONNECTED, STATE_DRIVING,
                                      STATE_IDLE, STATE_MOVING, STATE_STOPPED, STATE_TURNING)
NO_LEG = -1
TICKS_PER_S_PER_DELTA = 1000 // config.CONTROL_PERIOD_MS


class DriveBrain:
    def __init__(self, settings=None, params=None, gains=None):
        self.settings = settings or config.DriveSettings()
        self.profile = TrapezoidProfile()
        self.odometry = Odometry()
        self.left_output = MotorOutput()
        self.right_output = MotorOutput()
        # controllers[axis] = (left wheel, right wheel)
        system = self.settings.fuzzy_system
        self.controllers = ((WheelController(fuzzy_system=system),
                             WheelController(fuzzy_system=system)),
                            (WheelController(fuzzy_system=system),
                             WheelController(fuzzy_system=system)))
        self.params = None
        self.gains = None
        self.configure(params or config.DriveParams())
        self.set_gains(gains or config.DEFAULT_GAINS)
        self.power_on()

    # -- configuration ------------------------------------------------------
    def configure(self, params):
        """New geometry and limits; raises ConfigError (nothing changed) if the
        integer path cannot hold them."""
        settings = self.settings
        factors = DriveFactors(params.wheel_diameter_um, params.track_um, params.ticks_per_rev,
                               settings.accel_mm_s2, settings.turn_accel_deg_s2)
        self.factors = factors
        self.odometry.configure(factors.um_per_tick, factors.mdeg_per_diff)
        for output in (self.left_output, self.right_output):
            output.configure(params.pwm_deadband, max(settings.boost_pwm, params.pwm_deadband),
                             settings.slew_pwm_per_tick)
        self.params = params

    def set_gains(self, gains):
        """New gains, bumpless for a motion under way; raises ConfigError
        (nothing changed) if the fixed-point path cannot hold them."""
        scales = (gains.kp_scale_q16, gains.ki_scale_q16, gains.kd_scale_q16)
        trial = WheelController(fuzzy_system=self.settings.fuzzy_system)
        for axis in (config.AXIS_FORWARD, config.AXIS_STEERING):
            trial.apply(gains.axis_q16(axis), gains.fuzzy, gains.ke_q16, gains.kec_q16, scales)
        active = self.active_axis() if self.gains is not None else NO_LEG
        for axis in (config.AXIS_FORWARD, config.AXIS_STEERING):
            for controller in self.controllers[axis]:
                controller.apply(gains.axis_q16(axis), gains.fuzzy, gains.ke_q16,
                                 gains.kec_q16, scales, bumpless=axis == active)
        self.gains = gains.copy()

    def applied_gains(self):
        """The gains as the controllers hold them (PID mantissas), for GET_GAINS."""
        applied = self.gains.copy()
        kp, ki, kd = self.controllers[config.AXIS_FORWARD][0].base_gains_q16()
        applied.kp_f_q16, applied.ki_f_q16, applied.kd_f_q16 = kp, ki, kd
        kp, ki, kd = self.controllers[config.AXIS_STEERING][0].base_gains_q16()
        applied.kp_a_q16, applied.ki_a_q16, applied.kd_a_q16 = kp, ki, kd
        return applied

    def active_axis(self):
        if self.state == STATE_TURNING:
            return config.AXIS_STEERING
        if self.state == STATE_MOVING:
            return config.AXIS_FORWARD
        return NO_LEG

    # -- lifecycle ----------------------------------------------------------
    def power_on(self):
        self.state = STATE_IDLE
        self.left_pwm = 0
        self.right_pwm = 0
        self.left_speed_tps = 0
        self.right_speed_tps = 0
        self.last_left = 0
        self.last_right = 0
        self.start_left = 0
        self.start_right = 0
        self.left_sign = 1
        self.right_sign = 1
        self.target_ticks = 0
        self.axis = config.AXIS_FORWARD
        self.left_controller, self.right_controller = self.controllers[self.axis]
        self.settled_ms = 0
        self.waited_ms = 0
        self.next_leg_mm = NO_LEG
        self.next_leg_speed_mm_s = 0
        self.open_loop_left = 0
        self.open_loop_right = 0
        self.open_loop_end_ms = 0
        self.open_loop_timed = False
        self.disconnects = 0
        self.still_ms = 0       # how long a driven motion's wheels have not moved
        self.stalled = False    # the last motion stopped as stalled (STATUS.last_error)
        self.leg_pending = False
        self.reference_ticks = 0
        self.odometry.reset(0, 0)
        self.profile.stop()
        self.left_output.stop()
        self.right_output.stop()

    def clear(self):
        """Leaves DISCONNECTED/STOPPED for IDLE and restarts the odometry here."""
        self._halt(STATE_IDLE)
        self.next_leg_mm = NO_LEG
        self.stalled = False
        self.odometry.reset(self.last_left, self.last_right)

    def zero_counts(self):
        """The encoder counts restart at 0 (CLEAR, at rest): the caller feeds
        tick() counts from this zero on, and the odometry's origin is here."""
        self.last_left = 0
        self.last_right = 0
        self.start_left = 0
        self.start_right = 0
        self.odometry.reset(0, 0)

    def stop(self):
        """STOP (or the link watchdog): motors off; a motion ends as STOPPED."""
        self._start_pending_leg()  # as tick() leaves it
        self.next_leg_mm = NO_LEG
        self._halt(STATE_STOPPED if self.state in MOTION_STATES else self.state)

    def disconnect(self):
        self.next_leg_mm = NO_LEG
        self.disconnects += 1
        self._halt(STATE_DISCONNECTED)

    def _halt(self, state):
        self.profile.stop()
        self.left_output.stop()
        self.right_output.stop()
        self.left_pwm = 0
        self.right_pwm = 0
        self.state = state

    # -- motions --------------------------------------------------------------
    def start_move(self, distance_mm, speed_mm_s):
        sign = 1 if distance_mm >= 0 else -1
        ticks = self.factors.mm_to_ticks(distance_mm if distance_mm >= 0 else -distance_mm)
        cruise = self.factors.move_speed_q10(speed_mm_s)
        self._start(config.AXIS_FORWARD, sign, sign, ticks, cruise, self.factors.move_accel_q10,
                    STATE_MOVING)

    def start_turn(self, angle_deg, speed_deg_s):
        # Positive angles turn left (counter-clockwise): the left wheel backs.
        sign = 1 if angle_deg >= 0 else -1
        ticks = self.factors.turn_deg_to_ticks(angle_deg if angle_deg >= 0 else -angle_deg)
        cruise = self.factors.turn_speed_q10(speed_deg_s)
        self._start(config.AXIS_STEERING, -sign, sign, ticks, cruise, self.factors.turn_accel_q10,
                    STATE_TURNING)

    def start_setpoint(self, index, speed_mm_s):
        """GOTO_SETPOINT: turn on the spot to face it, then straight to it."""
        angle_deg, distance_mm = config.SETPOINT_PLANS[index]
        if angle_deg:
            self.start_turn(angle_deg, self.settings.setpoint_turn_speed_deg_s)
            self.next_leg_mm = distance_mm
            self.next_leg_speed_mm_s = speed_mm_s
        else:
            self.start_move(distance_mm, speed_mm_s)

    def start_open_loop(self, left_pwm, right_pwm, duration_ms, now_ms):
        self.next_leg_mm = NO_LEG
        self.profile.stop()
        self.open_loop_left = left_pwm
        self.open_loop_right = right_pwm
        self.open_loop_timed = duration_ms > 0
        self.open_loop_end_ms = now_ms + duration_ms
        self.stalled = False
        self.state = STATE_DRIVING

    def _start(self, axis, left_sign, right_sign, ticks, cruise_q10, accel_q10, state):
        self.axis = axis
        self.left_controller, self.right_controller = self.controllers[axis]
        self.left_controller.reset()
        self.right_controller.reset()
        self.left_output.stop()
        self.right_output.stop()
        self.left_sign = left_sign
        self.right_sign = right_sign
        self.start_left = self.last_left
        self.start_right = self.last_right
        self.target_ticks = ticks
        self.reference_ticks = 0
        self.settled_ms = 0
        self.waited_ms = 0
        self.still_ms = 0
        self.stalled = False
        self.profile.start(ticks, cruise_q10, accel_q10)
        self.state = state

    # -- the control tick ---------------------------------------------------
    def tick(self, now_ms, left_ticks, right_ticks):
        """control() then finish_tick(); the state."""
        self.control(now_ms, left_ticks, right_ticks)
        self.finish_tick()
        return self.state

    def control(self, now_ms, left_ticks, right_ticks):
        """The tick up to its PWMs; finish_tick() does the rest, which the
        firmware runs after its motors' write, outside the timed control tick:
        the wheels' speeds and the pose (telemetry's and STATUS's: no controller
        reads them) and, when a
        GOTO_SETPOINT's turn ends in this tick, the straight leg's set-up (its
        controllers and profile; the state is MOVING at once and the PWMs 0).
        Nothing in between reads what finish_tick() changes, but stop(), which
        starts a pending leg first."""
        left_moved = left_ticks != self.last_left
        right_moved = right_ticks != self.last_right
        self.last_left = left_ticks
        self.last_right = right_ticks
        state = self.state
        if state == STATE_MOVING or state == STATE_TURNING:
            self._track(left_moved, right_moved)
        elif state == STATE_DRIVING:
            if self.open_loop_timed and now_ms - self.open_loop_end_ms >= 0:
                self._halt(STATE_IDLE)
            else:
                self.left_pwm = self.left_output.pass_through(self.open_loop_left)
                self.right_pwm = self.right_output.pass_through(self.open_loop_right)
        return self.state

    def finish_tick(self):
        """The rest of the tick control() ran, once after it: the wheels'
        speeds (for telemetry) and the pose from its counts (the odometry
        still holds the last tick's), then a GOTO_SETPOINT's straight leg if
        its turn ended."""
        odometry = self.odometry
        self.left_speed_tps = (self.last_left - odometry.last_left) * TICKS_PER_S_PER_DELTA
        self.right_speed_tps = (self.last_right - odometry.last_right) * TICKS_PER_S_PER_DELTA
        odometry.update(self.last_left, self.last_right)
        self._start_pending_leg()

    def _start_pending_leg(self):
        if not self.leg_pending:
            return
        self.leg_pending = False
        distance_mm = self.next_leg_mm
        self.next_leg_mm = NO_LEG
        self.start_move(distance_mm, self.next_leg_speed_mm_s)

    def _track(self, left_moved, right_moved):
        if self.target_ticks == 0:  # MOVE 0 or TURN 0: done at the first tick
            self._finish()
            return
        moved = left_moved or right_moved
        left_progress = self.left_sign * (self.last_left - self.start_left)
        right_progress = self.right_sign * (self.last_right - self.start_right)
        discrepancy = left_progress - right_progress
        if discrepancy > self.params.disconnect_limit_ticks or \
                -discrepancy > self.params.disconnect_limit_ticks:
            self.disconnect()
            return
        reference = shr_round(self.profile.step(), FRACTION_BITS)
        self.reference_ticks = reference
        # Speed feedforward: the PWM the reference's speed needs, so the loop
        # corrects only what the motor does not do by itself; without it the
        # wheel lags while braking and ends a few ticks past the target.
        feedforward = shr_round(self.profile.speed_q10 * self.settings.speed_feedforward_pwm,
                                FRACTION_BITS)
        left_command = self.left_controller.update(reference, left_progress) + feedforward
        single = self.settings.loop_structure == config.STRUCTURE_SINGLE
        if single:
            right_command = left_command
        else:
            right_command = (self.right_controller.update(reference, right_progress)
                             + feedforward)
        arrived = self.profile.done
        limit = self.settings.settle_ticks
        left_off = self.target_ticks - left_progress
        right_off = 0 if single else self.target_ticks - right_progress
        left_in = -limit <= left_off <= limit
        right_in = -limit <= right_off <= limit
        if arrived:
            # Settling: a wheel within settle_ticks of its target is held
            # (braked); one off it is brought in by the loop alone (its integral
            # breaks stiction), not by the start boost, which would rock it
            # across the target and back.
            if left_in:
                left_command = 0
                if single:
                    right_command = 0
            if right_in and not single:
                right_command = 0
            left_moved = right_moved = True
        self.left_pwm = self.left_sign * self.left_output.shape(left_command, left_moved)
        self.right_pwm = self.right_sign * self.right_output.shape(right_command, right_moved)
        # A stall: no wheel has moved for STALL_MS while one is driven (no
        # power, both wheels blocked); a motion that cannot move stops, and
        # says so, instead of timing out as done. Once the reference has
        # arrived only a motion that has not moved at all counts: a wheel
        # parked by stiction a few ticks off its target (a hill) is settling.
        if moved or (self.left_pwm == 0 and self.right_pwm == 0) or (
                arrived and (left_progress != 0 or right_progress != 0)):
            self.still_ms = 0
        else:
            self.still_ms += config.CONTROL_PERIOD_MS
            if self.still_ms >= config.STALL_MS:
                self._stall()
                return
        if not arrived:
            return
        period = config.CONTROL_PERIOD_MS
        if left_in and right_in:
            self.settled_ms += period
        else:
            self.settled_ms = 0
        self.waited_ms += period
        if self.settled_ms >= self.settings.settle_ms or \
                self.waited_ms >= self.settings.settle_timeout_ms:
            self._finish()

    def _stall(self):
        self.next_leg_mm = NO_LEG
        self.stalled = True
        self._halt(STATE_STOPPED)

    def _finish(self):
        """The motion ends; a GOTO_SETPOINT's straight leg starts in finish_tick()."""
        self._halt(STATE_IDLE)
        if self.next_leg_mm != NO_LEG:
            self.state = STATE_MOVING
            self.leg_pending = True

    # -- the pose, for STATUS and the trace ---------------------------------
    def x_mm(self):
        return _um_to_mm(self.odometry.x_um)

    def y_mm(self):
        return _um_to_mm(self.odometry.y_um)

    def heading_mdeg(self):
        return self.odometry.heading_mdeg


def _um_to_mm(um):
    """Rounded half away from zero. A division, but only when the pose is read."""
    return (um + 500) // 1000 if um >= 0 else -((-um + 500) // 1000)
