// The brain's records, by name (shared/drive/config.py): DriveParams and Gains
// carry exactly the SET_PARAMS and SET_GAINS fields in wire order, with their
// little-endian codecs; DriveSettings holds what the wire does not carry.
// Defaults from drive_config.h (generated from shared/).
#ifndef ALEX_DRIVE_TYPES_H
#define ALEX_DRIVE_TYPES_H
#include <stddef.h>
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

// -- the wire codecs -----------------------------------------------------------
// A record's fields in wire order, each as {offset in the struct, bytes}: one
// byte loop copies a record to or from its payload, instead of a get_le32 /
// put_le32 per field. A field on the wire is little-endian, as the integer is
// in memory on the AVR and on the hosts that run the tests, so its bytes copy
// unchanged (get_le32 of them is the same integer); the struct's own padding
// (the host's alignment) is skipped by the offsets.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the wire codecs copy little-endian bytes");

static const uint8_t PARAMS_FIELDS = 5;
static const uint8_t PARAMS_LAYOUT[PARAMS_FIELDS][2] ALEX_PROGMEM = {
    {offsetof(DriveParams, wheel_diameter_um), 4}, {offsetof(DriveParams, track_um), 4},
    {offsetof(DriveParams, ticks_per_rev), 2}, {offsetof(DriveParams, disconnect_limit_ticks), 2},
    {offsetof(DriveParams, pwm_deadband), 1},
};
static const uint8_t GAINS_FIELDS = 5;
static const uint8_t GAINS_LAYOUT[GAINS_FIELDS][2] ALEX_PROGMEM = {
    {offsetof(Gains, pid_q16), 24}, {offsetof(Gains, fuzzy), 1}, {offsetof(Gains, ke_q16), 4},
    {offsetof(Gains, kec_q16), 4}, {offsetof(Gains, scale_q16), 12},
};

// Copies the wire payload into record (to_wire false) or record into it (true).
ALEX_CONFIG_CODE void wire_copy(void *record, uint8_t *wire, const uint8_t (*layout)[2],
                                uint8_t fields, bool to_wire) {
    for (uint8_t f = 0; f < fields; ++f) {
        uint8_t *field = (uint8_t *)record + ALEX_READ_BYTE(&layout[f][0]);
        for (uint8_t n = ALEX_READ_BYTE(&layout[f][1]); n; --n, ++field, ++wire) {
            if (to_wire)
                *wire = *field;
            else
                *field = *wire;
        }
    }
}

ALEX_CONFIG_CODE DriveParams params_from_wire(const uint8_t *p) {
    DriveParams r;
    wire_copy(&r, (uint8_t *)p, PARAMS_LAYOUT, PARAMS_FIELDS, false);  // p is only read
    return r;
}

ALEX_CONFIG_CODE void params_to_wire(const DriveParams &r, uint8_t *p) {
    wire_copy((void *)&r, p, PARAMS_LAYOUT, PARAMS_FIELDS, true);  // r is only read
}

ALEX_CONFIG_CODE Gains gains_from_wire(const uint8_t *p) {
    Gains g;
    wire_copy(&g, (uint8_t *)p, GAINS_LAYOUT, GAINS_FIELDS, false);  // p is only read
    return g;
}

ALEX_CONFIG_CODE void gains_to_wire(const Gains &g, uint8_t *p) {
    wire_copy((void *)&g, p, GAINS_LAYOUT, GAINS_FIELDS, true);  // g is only read
}

// The defaults (drive_config.h) as their SET_PARAMS and SET_GAINS payloads in
// flash, decoded by the codecs above.
#define ALEX_LE16(v) (uint8_t)(uint32_t)(v), (uint8_t)((uint32_t)(v) >> 8)
#define ALEX_LE32(v) ALEX_LE16(v), (uint8_t)((uint32_t)(v) >> 16), (uint8_t)((uint32_t)(v) >> 24)
static const uint8_t DEFAULT_PARAMS_WIRE[SIZE_SET_PARAMS] ALEX_PROGMEM = {
    ALEX_LE32(DEFAULT_WHEEL_DIAMETER_UM), ALEX_LE32(DEFAULT_TRACK_UM), ALEX_LE16(DEFAULT_TICKS_PER_REV),
    ALEX_LE16(DEFAULT_DISCONNECT_LIMIT_TICKS), (uint8_t)DEFAULT_PWM_DEADBAND,
};
static const uint8_t DEFAULT_GAINS_WIRE[SIZE_SET_GAINS] ALEX_PROGMEM = {
    ALEX_LE32(DEFAULT_KP_F_Q16), ALEX_LE32(DEFAULT_KI_F_Q16), ALEX_LE32(DEFAULT_KD_F_Q16),
    ALEX_LE32(DEFAULT_KP_A_Q16), ALEX_LE32(DEFAULT_KI_A_Q16), ALEX_LE32(DEFAULT_KD_A_Q16),
    (uint8_t)DEFAULT_FUZZY, ALEX_LE32(DEFAULT_KE_Q16), ALEX_LE32(DEFAULT_KEC_Q16),
    ALEX_LE32(DEFAULT_KP_SCALE_Q16), ALEX_LE32(DEFAULT_KI_SCALE_Q16), ALEX_LE32(DEFAULT_KD_SCALE_Q16),
};
#undef ALEX_LE32
#undef ALEX_LE16

// A payload in flash, in RAM (the codecs read RAM).
ALEX_CONFIG_CODE void wire_from_flash(uint8_t *out, const uint8_t *flash, uint8_t n) {
    for (uint8_t i = 0; i < n; ++i) out[i] = ALEX_READ_BYTE(flash + i);
}

ALEX_CONFIG_CODE DriveParams default_params() {
    uint8_t p[SIZE_SET_PARAMS];
    wire_from_flash(p, DEFAULT_PARAMS_WIRE, SIZE_SET_PARAMS);
    return params_from_wire(p);
}

ALEX_CONFIG_CODE Gains default_gains() {
    uint8_t g[SIZE_SET_GAINS];
    wire_from_flash(g, DEFAULT_GAINS_WIRE, SIZE_SET_GAINS);
    return gains_from_wire(g);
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
