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

ALEX_CONFIG_CODE bool factor_of(const SoftDouble &x, Factor &out) {
    int32_t m;
    uint8_t s;
    if (!sd_mantissa_shift(x, 15, 15, m, s)) return false;
    out.m = (int16_t)m;
    out.shift = s;
    return true;
}

// kinematics._factor_mantissa_shift: 0 < factor < 2**15 and a mantissa >= 64.
ALEX_CONFIG_CODE bool kinematics_factor(const SoftDouble &x, Factor &out) {
    if (sd_is_zero(x) || sd_compare_u32(x, (uint32_t)KINEMATICS_MANTISSA_LIMIT) >= 0) return false;
    return factor_of(x, out) && out.m >= KINEMATICS_MIN_MANTISSA;
}

// max(1, int(round(x * 2**10 * period_s * period_s))): an acceleration per
// second squared as Q10 per control tick squared.
ALEX_CONFIG_CODE int32_t accel_q10(SoftDouble x, const SoftDouble &period_s) {
    sd_scale2(x, PROFILE_FRACTION_BITS);
    sd_mul(x, period_s);
    sd_mul(x, period_s);
    const int32_t v = sd_round_even(x);
    return v > 1 ? v : 1;
}

// x * 2**10 * period_s as a factor: a speed per second as Q10 per control tick.
ALEX_CONFIG_CODE bool speed_factor(SoftDouble x, const SoftDouble &period_s, Factor &out) {
    sd_scale2(x, PROFILE_FRACTION_BITS);
    sd_mul(x, period_s);
    return factor_of(x, out);
}

// false where shared/ raises ConfigError (SET_PARAMS is NACKed, nothing
// changes). Each step is the Python expression in the comment above it, with
// its order of operations; accel_mm_s2 and turn_accel_deg_s2 are DriveSettings'.
ALEX_CONFIG_CODE bool compute_factors(const DriveParams &p, int16_t accel_mm_s2,
                                      int16_t turn_accel_deg_s2, DriveFactors &out) {
    if (p.wheel_diameter_um == 0 || p.track_um == 0 || p.ticks_per_rev == 0) return false;
    SoftDouble pi, period_s, mm_per_tick, ticks_per_deg, ticks_per_mm, x;
    sd_set_bits(pi, PI_BITS);
    sd_set_bits(period_s, PERIOD_S_BITS);
    // DriveGeometry: mm_per_tick = math.pi * (wheel_diameter_um / 1000.0) / ticks_per_rev
    sd_set_u32(x, p.wheel_diameter_um);
    sd_div_u32(x, 1000);
    mm_per_tick = pi;
    sd_mul(mm_per_tick, x);
    sd_div_u32(mm_per_tick, p.ticks_per_rev);
    // ticks_per_deg = ((track_um / 1000.0) / 2.0) / DEG_PER_RAD / mm_per_tick
    sd_set_u32(ticks_per_deg, p.track_um);
    sd_div_u32(ticks_per_deg, 1000);
    sd_scale2(ticks_per_deg, -1);
    sd_set_bits(x, DEG_PER_RAD_BITS);
    sd_div(ticks_per_deg, x);
    sd_div(ticks_per_deg, mm_per_tick);
    // ticks_per_mm = 1.0 / mm_per_tick
    sd_set_u32(ticks_per_mm, 1);
    sd_div(ticks_per_mm, mm_per_tick);
    Factor mm_per_tick_factor;  // checked, as DriveGeometry does; the brain does not use it
    if (!kinematics_factor(ticks_per_mm, out.ticks_per_mm)
            || !kinematics_factor(mm_per_tick, mm_per_tick_factor)
            || !kinematics_factor(ticks_per_deg, out.ticks_per_deg))
        return false;
    // Odometry.configure: um_per_tick = math.pi * wheel_diameter_um / ticks_per_rev, in 4..8192
    SoftDouble um_per_tick = pi;
    sd_mul_u32(um_per_tick, p.wheel_diameter_um);
    sd_div_u32(um_per_tick, p.ticks_per_rev);
    if (sd_compare_u32(um_per_tick, (uint32_t)UM_PER_TICK_LOW) < 0
            || sd_compare_u32(um_per_tick, (uint32_t)UM_PER_TICK_HIGH) > 0)
        return false;
    // mdeg_per_diff = um_per_tick / track_um * MDEG_HALF_TURN / math.pi
    x = um_per_tick;
    sd_div_u32(x, p.track_um);
    sd_mul_u32(x, (uint32_t)MDEG_HALF_TURN);
    sd_div(x, pi);
    if (!factor_of(um_per_tick, out.um_per_tick) || !factor_of(x, out.mdeg_per_diff)) return false;
    // DriveBrain.configure: ticks_per_mm * one_q10 * period_s (one_q10 = 1024: exact)
    if (!speed_factor(ticks_per_mm, period_s, out.move_speed)
            || !speed_factor(ticks_per_deg, period_s, out.turn_speed))
        return false;
    // accel_mm_s2 * ticks_per_mm * one_q10 * period_s * period_s (the int converts
    // exactly, and IEEE multiplication commutes)
    x = ticks_per_mm;
    sd_mul_u32(x, accel_mm_s2 > 0 ? (uint32_t)accel_mm_s2 : 0u);
    out.move_accel_q10 = accel_q10(x, period_s);
    x = ticks_per_deg;
    sd_mul_u32(x, turn_accel_deg_s2 > 0 ? (uint32_t)turn_accel_deg_s2 : 0u);
    out.turn_accel_q10 = accel_q10(x, period_s);
    return true;
}

}  // namespace alex_uno
#endif
