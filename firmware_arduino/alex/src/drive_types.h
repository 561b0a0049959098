// The brain's records, by name (shared/drive/config.py): DriveParams and Gains
// carry exactly the SET_PARAMS and SET_GAINS fields in wire order, with their
// little-endian codecs; DriveSettings holds what the wire does not carry.
// Defaults from drive_config.h (generated from shared/).
#ifndef ALEX_DRIVE_TYPES_H
#define ALEX_DRIVE_TYPES_H
#include <stdint.h>
#include "drive_config.h"
#include "drive_fixed.h"
#include "frame.h"

namespace alex_uno {

struct DriveParams {
    uint32_t wheel_diameter_um;
    uint32_t track_um;
    uint16_t ticks_per_rev;
    uint16_t disconnect_limit_ticks;
    uint8_t pwm_deadband;
};

ALEX_CONFIG_CODE DriveParams default_params() {
    DriveParams p;
    p.wheel_diameter_um = DEFAULT_WHEEL_DIAMETER_UM;
    p.track_um = DEFAULT_TRACK_UM;
    p.ticks_per_rev = (uint16_t)DEFAULT_TICKS_PER_REV;
    p.disconnect_limit_ticks = (uint16_t)DEFAULT_DISCONNECT_LIMIT_TICKS;
    p.pwm_deadband = (uint8_t)DEFAULT_PWM_DEADBAND;
    return p;
}

ALEX_CONFIG_CODE DriveParams params_from_wire(const uint8_t *p) {
    DriveParams r;
    r.wheel_diameter_um = get_le32(p);
    r.track_um = get_le32(p + 4);
    r.ticks_per_rev = get_le16(p + 8);
    r.disconnect_limit_ticks = get_le16(p + 10);
    r.pwm_deadband = p[12];
    return r;
}

ALEX_CONFIG_CODE void params_to_wire(const DriveParams &r, uint8_t *p) {
    put_le32(p, r.wheel_diameter_um);
    put_le32(p + 4, r.track_um);
    put_le16(p + 8, r.ticks_per_rev);
    put_le16(p + 10, r.disconnect_limit_ticks);
    p[12] = r.pwm_deadband;
}

// SET_GAINS / GAINS: per-control-tick gains in Q16.16, forward (index 0..2:
// kp, ki, kd) and steering (3..5), the fuzzy flag, the fuzzy quantisation
// factors and the output scales.
struct Gains {
    int32_t pid_q16[6];
    uint8_t fuzzy;
    int32_t ke_q16;
    int32_t kec_q16;
    int32_t scale_q16[3];

    const int32_t *axis_q16(uint8_t axis) const { return pid_q16 + (axis == AXIS_FORWARD ? 0 : 3); }
};

ALEX_CONFIG_CODE Gains default_gains() {
    Gains g;
    g.pid_q16[0] = DEFAULT_KP_F_Q16;
    g.pid_q16[1] = DEFAULT_KI_F_Q16;
    g.pid_q16[2] = DEFAULT_KD_F_Q16;
    g.pid_q16[3] = DEFAULT_KP_A_Q16;
    g.pid_q16[4] = DEFAULT_KI_A_Q16;
    g.pid_q16[5] = DEFAULT_KD_A_Q16;
    g.fuzzy = (uint8_t)DEFAULT_FUZZY;
    g.ke_q16 = DEFAULT_KE_Q16;
    g.kec_q16 = DEFAULT_KEC_Q16;
    g.scale_q16[0] = DEFAULT_KP_SCALE_Q16;
    g.scale_q16[1] = DEFAULT_KI_SCALE_Q16;
    g.scale_q16[2] = DEFAULT_KD_SCALE_Q16;
    return g;
}

ALEX_CONFIG_CODE Gains gains_from_wire(const uint8_t *p) {
    Gains g;
    for (uint8_t i = 0; i < 6; ++i) g.pid_q16[i] = (int32_t)get_le32(p + 4 * i);
    g.fuzzy = p[24];
    g.ke_q16 = (int32_t)get_le32(p + 25);
    g.kec_q16 = (int32_t)get_le32(p + 29);
    for (uint8_t i = 0; i < 3; ++i) g.scale_q16[i] = (int32_t)get_le32(p + 33 + 4 * i);
    return g;
}

ALEX_CONFIG_CODE void gains_to_wire(const Gains &g, uint8_t *p) {
    for (uint8_t i = 0; i < 6; ++i) put_le32(p + 4 * i, (uint32_t)g.pid_q16[i]);
    p[24] = g.fuzzy;
    put_le32(p + 25, (uint32_t)g.ke_q16);
    put_le32(p + 29, (uint32_t)g.kec_q16);
    for (uint8_t i = 0; i < 3; ++i) put_le32(p + 33 + 4 * i, (uint32_t)g.scale_q16[i]);
}

// config.DriveSettings: fixed when the brain is built (the firmware's are the
// defaults; the host tests set others, as the golden scenarios do).
struct DriveSettings {
    uint8_t loop_structure;
    int16_t accel_mm_s2;
    int16_t turn_accel_deg_s2;
    int16_t boost_pwm;
    int16_t slew_pwm_per_tick;
    int16_t settle_ticks;
    int16_t settle_ms;
    int16_t settle_timeout_ms;
    int16_t setpoint_turn_speed_deg_s;
    int16_t speed_feedforward_pwm;
};

ALEX_CONFIG_CODE DriveSettings default_settings() {
    DriveSettings s;
    s.loop_structure = (uint8_t)DEFAULT_LOOP_STRUCTURE;
    s.accel_mm_s2 = DEFAULT_ACCEL_MM_S2;
    s.turn_accel_deg_s2 = DEFAULT_TURN_ACCEL_DEG_S2;
    s.boost_pwm = DEFAULT_BOOST_PWM;
    s.slew_pwm_per_tick = DEFAULT_SLEW_PWM_PER_TICK;
    s.settle_ticks = DEFAULT_SETTLE_TICKS;
    s.settle_ms = DEFAULT_SETTLE_MS;
    s.settle_timeout_ms = DEFAULT_SETTLE_TIMEOUT_MS;
    s.setpoint_turn_speed_deg_s = DEFAULT_SETPOINT_TURN_SPEED_DEG_S;
    s.speed_feedforward_pwm = DEFAULT_SPEED_FEEDFORWARD_PWM;
    return s;
}

}  // namespace alex_uno
#endif
