// DriveBrain: the seed's autopilot (Ch. 2.3-2.4) on encoder counts. A port,
// operation for operation, of shared/drive/brain.py.
//
// One tick per control period: tick(now_ms, left_ticks, right_ticks) reads the
// two encoder counts and leaves left_pwm, right_pwm and state. Commands
// (start_move, start_turn, ...) arrive between ticks. A motion is a reference,
// from a trapezoidal profile, of how far each wheel should have gone (its
// progress, signed so that both wheels progress positively). The forward gains
// drive straight motions, the steering gains turns on the spot; the loop
// structure is the seed's single loop on the left encoder, or one loop per
// wheel. During a motion the autopilot disconnects when the two wheels'
// progress differs by more than disconnect_limit_ticks (seed §2.4). A motion
// ends when the reference has arrived and every controlled wheel has stayed
// within settle_ticks of the target for settle_ms, or settle_timeout_ms after
// the reference arrived.
//
// tick() uses integers only, no division and no heap. Configuration
// (configure, set_gains) returns false where shared/ raises ConfigError, and
// then changes nothing. Encoder counts and times are assumed within 2**31 of
// each other (shared/ has unbounded ints; differences here wrap, never overflow).
#ifndef ALEX_DRIVE_BRAIN_H
#define ALEX_DRIVE_BRAIN_H
#include <stdint.h>
#include "drive_config.h"
#include "drive_fixed.h"
#include "drive_geometry.h"
#include "drive_types.h"
#include "motor_output.h"
#include "odometry.h"
#include "profile.h"
#include "protocol_table.h"
#include "wheel_controller.h"

namespace alex_uno {

// sign * value for a sign of +-1, wrapping (as the int it is within +-2**31).
static inline int32_t signed_by(int8_t sign, int32_t value) {
    return sign > 0 ? value : (int32_t)(0u - (uint32_t)value);
}

static inline bool is_motion_state(uint8_t state) {
    return state < 8 && ((MOTION_STATE_MASK >> state) & 1);
}

class DriveBrain {
public:
    DriveSettings settings;
    TrapezoidProfile profile;
    Odometry odometry;
    MotorOutput left_output, right_output;
    WheelControllers controllers;  // the current axis's, per wheel (wheel_controller.h)
    DriveParams params;
    DriveFactors factors;
    Gains gains;  // as last set (applied_gains() reports the controllers' own)

    // From here to reference_ticks, what power_on() resets (with a byte loop).
    uint8_t state;
    int16_t left_pwm, right_pwm;
    int16_t left_speed_tps, right_speed_tps;  // saturated to int16, as TELEMETRY carries them
    int32_t last_left, last_right;
    int32_t start_left, start_right;
    int8_t left_sign, right_sign;
    int32_t target_ticks;
    uint8_t axis;
    int32_t settled_ms, waited_ms;
    int16_t next_leg_mm;
    uint16_t next_leg_speed_mm_s;
    int16_t open_loop_left, open_loop_right;
    uint32_t open_loop_end_ms;
    bool open_loop_timed;
    uint16_t disconnects;  // saturating
    uint16_t still_ms;     // how long a driven motion's wheels have not moved
    bool stalled;          // the last motion stopped as stalled (STATUS.last_error)
    bool leg_pending;      // finish_tick() has a GOTO_SETPOINT's straight leg to start
    int32_t reference_ticks;  // the last of what power_on() zeroes (from state on)

    // A brain configured with the defaults (drive_config.h).
    explicit DriveBrain(const DriveSettings &s = default_settings()) : DriveBrain(s, BLANK) {
        configure(default_params());
        set_gains(default_gains());
        power_on();
    }

    // Robot's: powered on (blank() leaves what power_on() would) but not
    // configured; Robot's start() configures it (configure and set_gains from
    // the stored image or the defaults: building the brain with the defaults
    // first, as shared/ does, would only be undone). Until then only configure
    // and set_gains may be called.
    DriveBrain(const DriveSettings &s, Blank)
        : settings(s), profile(BLANK), odometry(BLANK), left_output(BLANK), right_output(BLANK),
          controllers(BLANK) {
        blank();
    }

    // -- configuration ---------------------------------------------------------
    // New geometry and limits; false (nothing changed) where the integer path
    // cannot hold them.
    bool configure(const DriveParams &p) {
        DriveFactors f;
        if (!compute_factors(p, settings.accel_mm_s2, settings.turn_accel_deg_s2, f)) return false;
        factors = f;
        odometry.configure(f.factor[F_UM_PER_TICK].m, f.factor[F_UM_PER_TICK].shift,
                           f.factor[F_MDEG_PER_DIFF].m, f.factor[F_MDEG_PER_DIFF].shift);
        const int16_t deadband = p.pwm_deadband;
        const int16_t boost = settings.boost_pwm > deadband ? settings.boost_pwm : deadband;
        left_output.configure(deadband, boost, settings.slew_pwm_per_tick);
        right_output.configure(deadband, boost, settings.slew_pwm_per_tick);
        params = p;
        return true;
    }

    // New gains, bumpless for a motion under way; false (nothing changed)
    // where the fixed-point path cannot hold them.
    bool set_gains(const Gains &g) {
        if (!controllers.fits(g)) return false;
        controllers.apply(g, axis, active_axis() != NO_LEG);  // active: its axis is axis
        gains = g;
        return true;
    }

    // The gains as the controllers hold them, for GET_GAINS.
    Gains applied_gains() const {
        Gains applied = gains;
        controllers.applied(applied);
        return applied;
    }

    int8_t active_axis() const {
        if (state == STATE_TURNING) return AXIS_STEERING;
        if (state == STATE_MOVING) return AXIS_FORWARD;
        return NO_LEG;
    }

    // Gain g in use by the left wheel's controller of the current axis (telemetry).
    int32_t left_gain_q16(uint8_t g) const { return controllers.left_gain_q16(g); }

    // -- lifecycle -------------------------------------------------------------
    // Every field after settings as the parts' default constructors leave them
    // (the state IDLE, the axis forward: both 0), or as configure() and
    // power_on() set them before they are read (the outputs' limits, the
    // odometry's factors, the profile's done): the object zeroed in one byte
    // loop, then what is not 0.
    // A blank brain is also a powered-on one: what power_on() sets is 0 but
    // for power_on_rest()'s fields, set here too (Robot's constructor relies
    // on it and does not call power_on()).
    void blank() {
        for (uint8_t *b = (uint8_t *)&profile; b != (uint8_t *)(this + 1); ++b) *b = 0;
        profile.accel_q10 = 1;
        controllers.blank();
        power_on_rest();
    }

    // What power_on() sets that is not 0.
    void power_on_rest() {
        left_sign = right_sign = 1;
        next_leg_mm = NO_LEG;
        profile.done = true;  // profile.stop() (its speed: 0)
    }

    // The motion state, every field from state to reference_ticks (declared in
    // this order for it), is 0 after a reset but for the few set below: one
    // byte loop, not a store per field.
    void power_on() {
        for (uint8_t *b = (uint8_t *)&state; b != (uint8_t *)(&reference_ticks + 1); ++b) *b = 0;
        static_assert(STATE_IDLE == 0 && AXIS_FORWARD == 0, "the zeroed state is IDLE, the axis forward");
        odometry.reset(0, 0);
        profile.stop();
        left_output.stop();
        right_output.stop();
        power_on_rest();
    }

    // Leaves DISCONNECTED/STOPPED for IDLE and restarts the odometry here.
    void clear() {
        halt(STATE_IDLE);
        next_leg_mm = NO_LEG;
        stalled = false;
        odometry.reset(last_left, last_right);
    }

    // The encoder counts restart at 0 (CLEAR, at rest): the caller feeds
    // tick() counts from this zero on, and the odometry's origin is here.
    void zero_counts() {
        last_left = 0;
        last_right = 0;
        start_left = 0;
        start_right = 0;
        odometry.reset(0, 0);
    }

    // STOP (or the link watchdog): motors off; a motion ends as STOPPED.
    void stop() {
        start_pending_leg();  // as brain.py's tick left it
        next_leg_mm = NO_LEG;
        halt(is_motion_state(state) ? STATE_STOPPED : state);
    }

    void disconnect() {
        next_leg_mm = NO_LEG;
        if (disconnects != 0xFFFF) ++disconnects;
        halt(STATE_DISCONNECTED);
    }

    // -- motions -----------------------------------------------------------------
    // distance_mm and speed within the MOVE ranges (|distance| <= 32767 for the
    // integer path: the range is +-5000).
    void start_move(int16_t distance_mm, uint16_t speed_mm_s) {
        begin(AXIS_FORWARD, distance_mm, speed_mm_s);
    }

    // Positive angles turn left (counter-clockwise): the left wheel backs.
    void start_turn(int16_t angle_deg, uint16_t speed_deg_s) {
        begin(AXIS_STEERING, angle_deg, speed_deg_s);
    }

    // GOTO_SETPOINT: turn on the spot to face it, then straight to it.
    void start_setpoint(uint8_t index, uint16_t speed_mm_s) {
        const int16_t angle_deg = (int16_t)ALEX_READ_WORD(&SETPOINT_PLANS[index][0]);
        const int16_t distance_mm = (int16_t)ALEX_READ_WORD(&SETPOINT_PLANS[index][1]);
        if (angle_deg) {
            start_turn(angle_deg, (uint16_t)settings.setpoint_turn_speed_deg_s);
            next_leg_mm = distance_mm;
            next_leg_speed_mm_s = speed_mm_s;
        } else {
            start_move(distance_mm, speed_mm_s);
        }
    }

    void start_open_loop(int16_t left, int16_t right, uint16_t duration_ms, uint32_t now_ms) {
        next_leg_mm = NO_LEG;
        profile.stop();
        open_loop_left = left;
        open_loop_right = right;
        open_loop_timed = duration_ms > 0;
        open_loop_end_ms = now_ms + duration_ms;
        stalled = false;
        state = STATE_DRIVING;
    }

    // -- the control tick ----------------------------------------------------------
    // brain.py's tick: control() then finish_tick().
    uint8_t tick(uint32_t now_ms, int32_t left_ticks, int32_t right_ticks) {
        control(now_ms, left_ticks, right_ticks);
        finish_tick();
        return state;
    }

    // The tick up to its PWMs; finish_tick() does the rest, which the sketch
    // runs after the motors' write, outside the timed control tick: the
    // wheels' speeds and the pose (telemetry's and STATUS's: no controller
    // reads them; ~1,200 cycles) and, when a
    // GOTO_SETPOINT's turn ends in this tick, the straight leg's set-up (its
    // controllers configured and reset, its profile: ~5,500 cycles; the
    // state is MOVING at once and the PWMs 0, as brain.py leaves them).
    // Nothing in between reads what finish_tick() changes, but stop() (the
    // link watchdog's), which starts a pending leg first.
    uint8_t control(uint32_t now_ms, int32_t left_ticks, int32_t right_ticks) {
        const bool left_moved = left_ticks != last_left;
        const bool right_moved = right_ticks != last_right;
        last_left = left_ticks;
        last_right = right_ticks;
        if (state == STATE_MOVING || state == STATE_TURNING) {
            track(left_moved, right_moved);
        } else if (state == STATE_DRIVING) {
            if (open_loop_timed && wrap_diff(now_ms, open_loop_end_ms) >= 0) {
                halt(STATE_IDLE);
            } else {
                left_pwm = left_output.pass_through(open_loop_left);
                right_pwm = right_output.pass_through(open_loop_right);
            }
        }
        return state;
    }

    // The rest of the tick control() ran, once after it: the wheels' speeds
    // (for telemetry) and the pose from its counts (the odometry still holds
    // the last tick's), then a GOTO_SETPOINT's straight leg if its turn ended.
    void finish_tick() {
        left_speed_tps = speed_tps(wrap_diff(last_left, odometry.last_left));
        right_speed_tps = speed_tps(wrap_diff(last_right, odometry.last_right));
        odometry.update(last_left, last_right);
        start_pending_leg();
    }

    void start_pending_leg() {
        if (!leg_pending) return;
        leg_pending = false;
        const int16_t distance_mm = next_leg_mm;
        next_leg_mm = NO_LEG;
        start_move(distance_mm, next_leg_speed_mm_s);
    }

    // -- the pose, for STATUS ------------------------------------------------------
    int32_t x_mm() const { return um_to_mm(odometry.x_um); }
    int32_t y_mm() const { return um_to_mm(odometry.y_um); }
    int32_t heading_mdeg() const { return odometry.heading_mdeg; }

private:
    // A tick delta * TICKS_PER_S_PER_DELTA, saturated to int16 (shared/ keeps
    // it unbounded and TELEMETRY saturates it; nothing else reads it).
    static int16_t speed_tps(int32_t delta) {
        const int32_t limit = 0x7FFF / TICKS_PER_S_PER_DELTA + 1;  // beyond it, saturated anyway
        if (delta >= limit) return 0x7FFF;
        if (delta <= -limit) return (int16_t)INT16_LOW;
        return (int16_t)((int16_t)delta * (int16_t)TICKS_PER_S_PER_DELTA);  // |delta| < limit: fits int16
    }

    // Rounded half away from zero. A division, but only when the pose is read:
    // one copy (x and y), one unsigned division of the magnitude (even for
    // INT32_MIN, 2**31 + 500 fits 32 bits): the same integer as brain.py's two
    // signed forms, and no signed division in the sketch (libgcc's __divmodsi4).
    static __attribute__((noinline)) int32_t um_to_mm(int32_t um) {
        const bool negative = um < 0;
        const uint32_t mm = ((negative ? 0u - (uint32_t)um : (uint32_t)um) + 500u) / 1000u;
        return negative ? -(int32_t)mm : (int32_t)mm;
    }

    __attribute__((noinline)) void halt(uint8_t new_state) {
        profile.stop();
        left_output.stop();
        right_output.stop();
        left_pwm = right_pwm = 0;
        state = new_state;
    }

    // start_move and start_turn (one body: the same steps with the axis's factors):
    // ticks = mm_to_ticks_int(|amount|) or turn_deg_to_ticks_int(|amount|), the
    // cruise speed as mul_shift(speed, factor), a turn backing the left wheel.
    void begin(uint8_t new_axis, int16_t amount, uint16_t speed) {
        const bool turn = new_axis == AXIS_STEERING;
        const int8_t sign = amount >= 0 ? 1 : -1;
        const Factor &per_unit = factors.factor[turn ? F_TICKS_PER_DEG : F_TICKS_PER_MM];
        const Factor &per_speed = factors.factor[turn ? F_TURN_SPEED : F_MOVE_SPEED];
        const int32_t ticks = scale_by(amount >= 0 ? amount : -(int32_t)amount, per_unit.m,
                                       per_unit.shift);
        const int32_t cruise = scale_by(speed, per_speed.m, per_speed.shift);
        start(new_axis, turn ? (int8_t)-sign : sign, sign, ticks, cruise,
              factors.accel_q10[turn ? A_TURN : A_MOVE],
              turn ? STATE_TURNING : STATE_MOVING);
    }

    __attribute__((noinline)) void start(uint8_t new_axis, int8_t lsign, int8_t rsign, int32_t ticks, int32_t cruise_q10,
               int32_t accel_q10, uint8_t new_state) {
        axis = new_axis;
        controllers.start(gains, axis);
        left_output.stop();
        right_output.stop();
        left_sign = lsign;
        right_sign = rsign;
        start_left = last_left;
        start_right = last_right;
        target_ticks = ticks;
        reference_ticks = 0;
        settled_ms = waited_ms = 0;
        still_ms = 0;
        stalled = false;
        profile.start(ticks, cruise_q10, accel_q10);
        state = new_state;
    }

    void track(bool left_moved, bool right_moved) {
        if (target_ticks == 0) {  // MOVE 0 or TURN 0: done at the first tick
            finish();
            return;
        }
        const bool moved = left_moved || right_moved;
        const int32_t left_progress = signed_by(left_sign, wrap_diff(last_left, start_left));
        const int32_t right_progress = signed_by(right_sign, wrap_diff(last_right, start_right));
        const int32_t discrepancy = wrap_diff(left_progress, right_progress);
        const int32_t limit_ticks = params.disconnect_limit_ticks;
        if (discrepancy > limit_ticks || discrepancy < -limit_ticks) {
            disconnect();
            return;
        }
        const int32_t reference = round_shift_by<PROFILE_FRACTION_BITS>(profile.step());
        reference_ticks = reference;
        // Speed feedforward: the PWM the reference's speed needs, so the loop
        // corrects only what the motor does not do by itself.
        const int32_t feedforward = round_shift_by<PROFILE_FRACTION_BITS>(
            mul16(profile.speed_q10, settings.speed_feedforward_pwm));  // speed <= 2**15 - 1
        int32_t left_command = controllers.update(0, reference, left_progress) + feedforward;
        const bool single = settings.loop_structure == STRUCTURE_SINGLE;
        int32_t right_command = single ? left_command
                                : controllers.update(1, reference, right_progress) + feedforward;
        const bool arrived = profile.done;
        const int32_t limit = settings.settle_ticks;
        const int32_t left_off = wrap_diff(target_ticks, left_progress);
        const int32_t right_off = single ? 0 : wrap_diff(target_ticks, right_progress);
        const bool left_in = -limit <= left_off && left_off <= limit;
        const bool right_in = -limit <= right_off && right_off <= limit;
        if (arrived) {
            // Settling: a wheel within settle_ticks of its target is held
            // (braked); one off it is brought in by the loop alone, not by the
            // start boost, which would rock it across the target and back.
            if (left_in) {
                left_command = 0;
                if (single) right_command = 0;
            }
            if (right_in && !single) right_command = 0;
            left_moved = right_moved = true;
        }
        left_pwm = (int16_t)(left_sign * left_output.shape(left_command, left_moved));
        right_pwm = (int16_t)(right_sign * right_output.shape(right_command, right_moved));
        // brain.py: a stall, no wheel moved for STALL_MS while one is driven
        // (after the reference arrived, only a motion that never moved).
        if (moved || (left_pwm == 0 && right_pwm == 0)
                || (arrived && (left_progress != 0 || right_progress != 0))) {
            still_ms = 0;
        } else if ((still_ms += CONTROL_PERIOD_MS) >= STALL_MS) {
            next_leg_mm = NO_LEG;
            stalled = true;
            halt(STATE_STOPPED);
            return;
        }
        if (!arrived) return;
        if (left_in && right_in)
            settled_ms += CONTROL_PERIOD_MS;
        else
            settled_ms = 0;
        waited_ms += CONTROL_PERIOD_MS;
        if (settled_ms >= settings.settle_ms || waited_ms >= settings.settle_timeout_ms) finish();
    }

    // brain.py's _finish, its straight leg's start deferred to finish_tick().
    void finish() {
        halt(STATE_IDLE);
        if (next_leg_mm != NO_LEG) {
            state = STATE_MOVING;
            leg_pending = true;
        }
    }
};

}  // namespace alex_uno
#endif
