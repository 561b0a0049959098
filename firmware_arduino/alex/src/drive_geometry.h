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

// Everything DriveBrain.configure derives from the parameters.
struct DriveFactors {
    Factor ticks_per_mm;     // geometry.ticks_per_mm_m / _shift (mm_to_ticks_int)
    Factor ticks_per_deg;    // geometry.ticks_per_deg_m / _shift (turn_deg_to_ticks_int)
    Factor move_speed;       // mm/s -> Q10 ticks per control tick
    Factor turn_speed;       // deg/s -> Q10 ticks per control tick
    int32_t move_accel_q10;
    int32_t turn_accel_q10;
    Factor um_per_tick;      // odometry
    Factor mdeg_per_diff;    // odometry
};

static inline bool factor_of(SoftDouble x, uint8_t bits, uint8_t max_shift, Factor &out) {
    int32_t m;
    uint8_t s;
    if (!sd_mantissa_shift(x, bits, max_shift, m, s)) return false;
    out.m = (int16_t)m;
    out.shift = s;
    return true;
}

// kinematics._factor_mantissa_shift: 0 < factor < 2**15 and a mantissa >= 64.
static inline bool kinematics_factor(SoftDouble x, Factor &out) {
    if (x.m == 0 || sd_compare(x, sd_from_u32((uint32_t)KINEMATICS_MANTISSA_LIMIT)) >= 0) return false;
    return factor_of(x, 15, 15, out) && out.m >= KINEMATICS_MIN_MANTISSA;
}

// round(x) >= 1, as max(1, int(round(x))).
static inline int32_t at_least_one(int32_t v) { return v > 1 ? v : 1; }

// false where shared/ raises ConfigError (SET_PARAMS is NACKed, nothing changes).
// accel_mm_s2 and turn_accel_deg_s2 are DriveSettings'.
static inline bool compute_factors(const DriveParams &p, int16_t accel_mm_s2,
                                   int16_t turn_accel_deg_s2, DriveFactors &out) {
    if (p.wheel_diameter_um == 0 || p.track_um == 0 || p.ticks_per_rev == 0) return false;
    const SoftDouble pi = sd_from_bits(PI_BITS);
    const SoftDouble thousand = sd_from_bits(THOUSAND_BITS);
    const SoftDouble period_s = sd_from_bits(PERIOD_S_BITS);
    const SoftDouble tpr = sd_from_u32(p.ticks_per_rev);
    // DriveGeometry(wheel_diameter_um / 1000.0, track_um / 1000.0, ticks_per_rev)
    const SoftDouble wheel_mm = sd_div(sd_from_u32(p.wheel_diameter_um), thousand);
    const SoftDouble track_mm = sd_div(sd_from_u32(p.track_um), thousand);
    const SoftDouble mm_per_tick = sd_div(sd_mul(pi, wheel_mm), tpr);
    // (track_mm / 2.0) / DEG_PER_RAD / mm_per_tick
    const SoftDouble ticks_per_deg = sd_div(
        sd_div(sd_scale2(track_mm, -1), sd_from_bits(DEG_PER_RAD_BITS)), mm_per_tick);
    const SoftDouble ticks_per_mm = sd_div(sd_from_bits(ONE_BITS), mm_per_tick);
    Factor unused_mm_per_tick;
    if (!kinematics_factor(ticks_per_mm, out.ticks_per_mm)
            || !kinematics_factor(mm_per_tick, unused_mm_per_tick)
            || !kinematics_factor(ticks_per_deg, out.ticks_per_deg))
        return false;
    // Odometry.configure: um_per_tick = pi * wheel_diameter_um / ticks_per_rev, in 4..8192
    const SoftDouble um_per_tick = sd_div(sd_mul(pi, sd_from_u32(p.wheel_diameter_um)), tpr);
    if (sd_compare(um_per_tick, sd_from_u32((uint32_t)UM_PER_TICK_LOW)) < 0
            || sd_compare(um_per_tick, sd_from_u32((uint32_t)UM_PER_TICK_HIGH)) > 0)
        return false;
    // um_per_tick / track_um * MDEG_HALF_TURN / pi
    const SoftDouble mdeg_per_diff = sd_div(
        sd_mul(sd_div(um_per_tick, sd_from_u32(p.track_um)), sd_from_u32((uint32_t)MDEG_HALF_TURN)),
        pi);
    if (!factor_of(um_per_tick, 15, 15, out.um_per_tick)
            || !factor_of(mdeg_per_diff, 15, 15, out.mdeg_per_diff))
        return false;
    // ticks_per_mm * one_q10 * period_s (one_q10 = 1024: an exact scaling)
    const SoftDouble move_q10 = sd_scale2(ticks_per_mm, PROFILE_FRACTION_BITS);
    const SoftDouble turn_q10 = sd_scale2(ticks_per_deg, PROFILE_FRACTION_BITS);
    if (!factor_of(sd_mul(move_q10, period_s), 15, 15, out.move_speed)
            || !factor_of(sd_mul(turn_q10, period_s), 15, 15, out.turn_speed))
        return false;
    // max(1, int(round(accel * ticks_per_mm * one_q10 * period_s * period_s)))
    const SoftDouble move_accel = sd_mul(sd_mul(sd_scale2(
        sd_mul(sd_from_u32((uint32_t)accel_mm_s2), ticks_per_mm), PROFILE_FRACTION_BITS),
        period_s), period_s);
    const SoftDouble turn_accel = sd_mul(sd_mul(sd_scale2(
        sd_mul(sd_from_u32((uint32_t)turn_accel_deg_s2), ticks_per_deg), PROFILE_FRACTION_BITS),
        period_s), period_s);
    out.move_accel_q10 = at_least_one(sd_round_even(move_accel));
    out.turn_accel_q10 = at_least_one(sd_round_even(turn_accel));
    return true;
}

}  // namespace alex_uno
#endif
