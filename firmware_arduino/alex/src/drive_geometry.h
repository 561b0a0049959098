// The brain's configuration: from the SET_PARAMS geometry to the integer
// factors its control steps multiply by. A port of what shared/drive/ computes
// in CPython floats (kinematics.DriveGeometry, odometry.Odometry.configure and
// brain.DriveBrain.configure), expression for expression, in soft_double.h's
// IEEE binary64, so the mantissas, shifts and refusals are the very same.
// Configuration time only (SET_PARAMS, power_on): ~no cost in a control step.
#ifndef ALEX_DRIVE_GEOMETRY_H
#define ALEX_DRIVE_GEOMETRY_H
#include <stdint.h>
#include "drive_config.h"
#include "drive_types.h"
#include "soft_double.h"

namespace alex_uno {

// A factor as mantissa / 2**shift (shared/fixed.py mul_shift's operands).
struct Factor {
    int16_t m;
    uint8_t shift;
};

// Everything DriveBrain.configure derives from the parameters, by index.
enum {
    F_TICKS_PER_MM,   // geometry.ticks_per_mm_m / _shift (mm_to_ticks_int)
    F_TICKS_PER_DEG,  // geometry.ticks_per_deg_m / _shift (turn_deg_to_ticks_int)
    F_MOVE_SPEED,     // mm/s -> Q10 ticks per control tick
    F_TURN_SPEED,     // deg/s -> Q10 ticks per control tick
    F_UM_PER_TICK,    // odometry
    F_MDEG_PER_DIFF,  // odometry
    N_FACTORS,
    F_CHECK_ONLY = N_FACTORS  // DriveGeometry's mm_per_tick: checked, not used
};
enum { A_MOVE, A_TURN };  // the accelerations, Q10 ticks per control tick squared

struct DriveFactors {
    Factor factor[N_FACTORS + 1];
    int32_t accel_q10[2];
};

ALEX_CONFIG_CODE bool factor_of(const SoftDouble &x, Factor &out) {
    int32_t m;
    uint8_t s;
    if (!sd_mantissa_shift(x, 15, 15, m, s)) return false;
    out.m = (int16_t)m;
    out.shift = s;
    return true;
}

// The configuration as a program over 6 double registers, so that its ~40
// steps cost 2 bytes of flash each rather than a call sequence. An
// instruction is (op << 4 | register, argument); a source argument is
// (kind << 4 | index): kind S_REG a register, S_INT an integer of the
// parameters or a literal (CPython converts an int to a double exactly, so
// x * n is x * float(n)), S_CONST a double of drive_config.h.
enum { OP_END, OP_LOAD, OP_MUL, OP_DIV, OP_SCALE2, OP_KINEMATICS, OP_FACTOR, OP_UM_RANGE, OP_ACCEL };
enum { S_REG = 0x00, S_INT = 0x10, S_CONST = 0x20 };
enum { I_WHEEL_UM, I_TRACK_UM, I_TPR, I_ACCEL, I_TURN_ACCEL, I_ONE, I_THOUSAND, I_HALF_TURN, N_INTS };
enum { C_PI, C_DEG_PER_RAD, C_PERIOD_S };
enum { R_MM_PER_TICK, R_TICKS_PER_DEG, R_TICKS_PER_MM, R_UM_PER_TICK, R_X, R_Y };
#define ALEX_OP(op, reg) (uint8_t)((op) << 4 | (reg))

static const uint8_t CONFIGURE_PROGRAM[] ALEX_PROGMEM = {
    // DriveGeometry: mm_per_tick = math.pi * (wheel_diameter_um / 1000.0) / ticks_per_rev
    ALEX_OP(OP_LOAD, R_X), S_INT | I_WHEEL_UM,
    ALEX_OP(OP_DIV, R_X), S_INT | I_THOUSAND,
    ALEX_OP(OP_LOAD, R_MM_PER_TICK), S_CONST | C_PI,
    ALEX_OP(OP_MUL, R_MM_PER_TICK), S_REG | R_X,
    ALEX_OP(OP_DIV, R_MM_PER_TICK), S_INT | I_TPR,
    // ticks_per_deg = ((track_um / 1000.0) / 2.0) / DEG_PER_RAD / mm_per_tick
    ALEX_OP(OP_LOAD, R_TICKS_PER_DEG), S_INT | I_TRACK_UM,
    ALEX_OP(OP_DIV, R_TICKS_PER_DEG), S_INT | I_THOUSAND,
    ALEX_OP(OP_SCALE2, R_TICKS_PER_DEG), (uint8_t)-1,
    ALEX_OP(OP_DIV, R_TICKS_PER_DEG), S_CONST | C_DEG_PER_RAD,
    ALEX_OP(OP_DIV, R_TICKS_PER_DEG), S_REG | R_MM_PER_TICK,
    // ticks_per_mm = 1.0 / mm_per_tick; then _factor_mantissa_shift of each
    ALEX_OP(OP_LOAD, R_TICKS_PER_MM), S_INT | I_ONE,
    ALEX_OP(OP_DIV, R_TICKS_PER_MM), S_REG | R_MM_PER_TICK,
    ALEX_OP(OP_KINEMATICS, R_TICKS_PER_MM), F_TICKS_PER_MM,
    ALEX_OP(OP_KINEMATICS, R_MM_PER_TICK), F_CHECK_ONLY,
    ALEX_OP(OP_KINEMATICS, R_TICKS_PER_DEG), F_TICKS_PER_DEG,
    // Odometry.configure: um_per_tick = math.pi * wheel_diameter_um / ticks_per_rev, in 4..8192
    ALEX_OP(OP_LOAD, R_UM_PER_TICK), S_CONST | C_PI,
    ALEX_OP(OP_MUL, R_UM_PER_TICK), S_INT | I_WHEEL_UM,
    ALEX_OP(OP_DIV, R_UM_PER_TICK), S_INT | I_TPR,
    ALEX_OP(OP_UM_RANGE, R_UM_PER_TICK), 0,
    // mdeg_per_diff = um_per_tick / track_um * MDEG_HALF_TURN / math.pi
    ALEX_OP(OP_LOAD, R_X), S_REG | R_UM_PER_TICK,
    ALEX_OP(OP_DIV, R_X), S_INT | I_TRACK_UM,
    ALEX_OP(OP_MUL, R_X), S_INT | I_HALF_TURN,
    ALEX_OP(OP_DIV, R_X), S_CONST | C_PI,
    ALEX_OP(OP_FACTOR, R_UM_PER_TICK), F_UM_PER_TICK,
    ALEX_OP(OP_FACTOR, R_X), F_MDEG_PER_DIFF,
    // DriveBrain.configure: ticks_per_mm * one_q10 * period_s (one_q10 = 2**10: exact)
    ALEX_OP(OP_LOAD, R_X), S_REG | R_TICKS_PER_MM,
    ALEX_OP(OP_SCALE2, R_X), PROFILE_FRACTION_BITS,
    ALEX_OP(OP_MUL, R_X), S_CONST | C_PERIOD_S,
    ALEX_OP(OP_FACTOR, R_X), F_MOVE_SPEED,
    // geometry.ticks_per_deg * one_q10 * period_s
    ALEX_OP(OP_LOAD, R_X), S_REG | R_TICKS_PER_DEG,
    ALEX_OP(OP_SCALE2, R_X), PROFILE_FRACTION_BITS,
    ALEX_OP(OP_MUL, R_X), S_CONST | C_PERIOD_S,
    ALEX_OP(OP_FACTOR, R_X), F_TURN_SPEED,
    // max(1, int(round(accel_mm_s2 * ticks_per_mm * one_q10 * period_s * period_s)))
    // (IEEE multiplication commutes: 600 * x is x * 600.0)
    ALEX_OP(OP_LOAD, R_Y), S_REG | R_TICKS_PER_MM,
    ALEX_OP(OP_MUL, R_Y), S_INT | I_ACCEL,
    ALEX_OP(OP_SCALE2, R_Y), PROFILE_FRACTION_BITS,
    ALEX_OP(OP_MUL, R_Y), S_CONST | C_PERIOD_S,
    ALEX_OP(OP_MUL, R_Y), S_CONST | C_PERIOD_S,
    ALEX_OP(OP_ACCEL, R_Y), A_MOVE,
    // max(1, int(round(turn_accel_deg_s2 * ticks_per_deg * one_q10 * period_s * period_s)))
    ALEX_OP(OP_LOAD, R_Y), S_REG | R_TICKS_PER_DEG,
    ALEX_OP(OP_MUL, R_Y), S_INT | I_TURN_ACCEL,
    ALEX_OP(OP_SCALE2, R_Y), PROFILE_FRACTION_BITS,
    ALEX_OP(OP_MUL, R_Y), S_CONST | C_PERIOD_S,
    ALEX_OP(OP_MUL, R_Y), S_CONST | C_PERIOD_S,
    ALEX_OP(OP_ACCEL, R_Y), A_TURN,
    ALEX_OP(OP_END, 0), 0,
};
#undef ALEX_OP

// false where shared/ raises ConfigError (SET_PARAMS is NACKed, nothing
// changes); accel_mm_s2 and turn_accel_deg_s2 are DriveSettings'.
ALEX_CONFIG_CODE bool compute_factors(const DriveParams &p, int16_t accel_mm_s2,
                                      int16_t turn_accel_deg_s2, DriveFactors &out) {
    if (p.wheel_diameter_um == 0 || p.track_um == 0 || p.ticks_per_rev == 0) return false;
    const uint32_t ints[N_INTS] = {
        p.wheel_diameter_um, p.track_um, p.ticks_per_rev,
        accel_mm_s2 > 0 ? (uint32_t)accel_mm_s2 : 0u,
        turn_accel_deg_s2 > 0 ? (uint32_t)turn_accel_deg_s2 : 0u,
        1, 1000, (uint32_t)MDEG_HALF_TURN};
    SoftDouble reg[R_Y + 1];
    for (const uint8_t *pc = CONFIGURE_PROGRAM;; pc += 2) {
        const uint8_t op = ALEX_READ_BYTE(pc), arg = ALEX_READ_BYTE(pc + 1);
        SoftDouble &r = reg[op & 0x0F];
        const uint8_t code = (uint8_t)(op >> 4);
        SoftDouble source;  // the argument of LOAD, MUL and DIV
        if (code == OP_LOAD || code == OP_MUL || code == OP_DIV) {
            if ((arg & 0xF0) == S_REG) source = reg[arg & 0x0F];
            else if ((arg & 0xF0) == S_INT) sd_set_u32(source, ints[arg & 0x0F]);
            else sd_set_bits(source, (arg & 0x0F) == C_PI ? PI_BITS
                                     : (arg & 0x0F) == C_DEG_PER_RAD ? DEG_PER_RAD_BITS : PERIOD_S_BITS);
        }
        switch (code) {
        case OP_END:
            return true;
        case OP_LOAD:
            r = source;
            break;
        case OP_MUL:
            sd_mul(r, source);
            break;
        case OP_DIV:
            sd_div(r, source);
            break;
        case OP_SCALE2:
            sd_scale2(r, (int8_t)arg);
            break;
        case OP_KINEMATICS:  // kinematics._factor_mantissa_shift: 0 < x < 2**15, mantissa >= 64
            if (sd_is_zero(r) || sd_compare_u32(r, (uint32_t)KINEMATICS_MANTISSA_LIMIT) >= 0
                    || !factor_of(r, out.factor[arg]) || out.factor[arg].m < KINEMATICS_MIN_MANTISSA)
                return false;
            break;
        case OP_FACTOR:  // mantissa_shift(x, 15, 15): ValueError -> ConfigError
            if (!factor_of(r, out.factor[arg])) return false;
            break;
        case OP_UM_RANGE:
            if (sd_compare_u32(r, (uint32_t)UM_PER_TICK_LOW) < 0
                    || sd_compare_u32(r, (uint32_t)UM_PER_TICK_HIGH) > 0)
                return false;
            break;
        case OP_ACCEL: {
            const int32_t v = sd_round_even(r);
            out.accel_q10[arg] = v > 1 ? v : 1;
            break;
        }
        }
    }
}

}  // namespace alex_uno
#endif
