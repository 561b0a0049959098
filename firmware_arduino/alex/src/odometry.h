// Integer dead reckoning from the two encoder counts, once per control tick: a
// port, operation for operation, of shared/drive/odometry.py.
//
// The pose in the seed's frame (X forward at the start, Y to the left, heading
// counter-clockwise): x_um, y_um and heading_mdeg (the heading turned since the
// reset, not wrapped). Per tick, with dl and dr the wheels' tick deltas:
//     heading += (dr - dl) * mdeg_per_tick_difference   (error-fed back, exact long-term)
//     centre   = (dl + dr) / 2 * um_per_tick
//     x += centre * cos(heading at mid-step), y += centre * sin(...)
// sin and cos from a quarter-wave table of 257 Q14 entries (drive_config.h,
// in flash) with linear interpolation. Every product stays within +-2**30.
// The factors' mantissas and shifts come from drive_geometry.h (configuration).
#ifndef ALEX_ODOMETRY_H
#define ALEX_ODOMETRY_H
#include <stdint.h>
#include "drive_config.h"
#include "drive_fixed.h"
#include "progmem.h"

namespace alex_uno {

// |sin| of an angle in mdeg within [0, 180000], as Q14 (0..16384): odometry.py's
// sin_q14 on the magnitude, every step on the 16 x 16 path or on 16-bit words.
static inline uint16_t sin_q14_magnitude(uint32_t mdeg) {
    static_assert(TABLE_POS_PER_MDEG_SHIFT == 9, "the table position's bits are read at fixed places");
    if (mdeg > 90000) mdeg = MDEG_HALF_TURN - mdeg;
    // mdeg <= 90000 does not fit 16 bits, its half does: the product on the 16 x 16 path.
    const uint16_t half_mdeg = (uint16_t)(mdeg >> 1);
    const uint32_t product = ((uint32_t)half_mdeg * (uint16_t)TABLE_POS_PER_MDEG_M << 1)
                             + ((mdeg & 1) ? (uint32_t)TABLE_POS_PER_MDEG_M : 0u);
    // position = product >> 9 (< 2**21); its index (>> 12) is product >> 21,
    // its fraction (& 4095) the product's bits 9..20: both from 16-bit words.
    const uint16_t index = (uint16_t)(product >> 16) >> 5;
    if (index >= SIN_TABLE_STEPS) return (uint16_t)ONE_Q14;
    const uint16_t fraction = ((uint16_t)(product >> 8) >> 1) & 4095u;
    const uint16_t low = ALEX_READ_WORD(&SIN_Q14[index]);
    const uint16_t high = ALEX_READ_WORD(&SIN_Q14[index + 1]);
    // The difference is >= 0 (sin rises on the quarter wave): a plain shift
    // rounds it; step * fraction + 2048 < 2**20, so its >> 12 is a 16-bit >> 4.
    const uint32_t step = (uint32_t)(uint16_t)(high - low) * fraction + 2048u;
    return (uint16_t)(low + ((uint16_t)(step >> 8) >> 4));
}

// sin of an angle in mdeg within [-180000, 180000], as Q14.
static inline int32_t sin_q14(int32_t mdeg) {
    if (mdeg < 0) return -(int32_t)sin_q14_magnitude((uint32_t)-mdeg);
    return sin_q14_magnitude((uint32_t)mdeg);
}

// The angle whose sin is the cos of mdeg, within [-90000, 180000].
static inline int32_t cos_as_sin_mdeg(int32_t mdeg) {
    return mdeg >= -90000 ? 90000 - mdeg : -270000 - mdeg;
}

// cos of an angle in mdeg within [-180000, 180000], as Q14.
static inline int32_t cos_q14(int32_t mdeg) { return sin_q14(cos_as_sin_mdeg(mdeg)); }

// round(magnitude * q14 / 2**14) (fixed.py shr_round of the product, for a
// magnitude <= 2**15 and a Q14 value of +-2**14 at most), the sign of q14 kept.
// The product is on the unsigned 16 x 16 path, < 2**29; its rounded shift by
// 14 is taken as a shift left by 2 and the high word.
static inline int32_t mul_q14(uint16_t magnitude, int32_t mdeg_of_sin) {
    const bool negative = mdeg_of_sin < 0;
    const uint16_t q14 = sin_q14_magnitude(negative ? (uint32_t)-mdeg_of_sin : (uint32_t)mdeg_of_sin);
    uint32_t t = (uint32_t)magnitude * q14 + 8192u;
    t <<= 1;
    ALEX_KEEP(t);
    t <<= 1;
    const int32_t rounded = (int32_t)(uint16_t)(t >> 16);
    return negative ? -rounded : rounded;
}

static __attribute__((noinline)) int32_t wrap_mdeg(int32_t mdeg) {
    while (mdeg >= MDEG_HALF_TURN) mdeg -= MDEG_TURN;
    while (mdeg < -MDEG_HALF_TURN) mdeg += MDEG_TURN;
    return mdeg;
}

class Odometry {
public:
    int16_t um_per_tick_m;
    uint8_t um_per_tick_shift;
    int16_t mdeg_per_diff_m;
    uint8_t mdeg_per_diff_shift;
    int32_t last_left, last_right;
    int32_t x_um, y_um;
    int32_t heading_mdeg;
    int32_t wrapped_mdeg;
    int32_t heading_residual;  // the heading step's rounding remainder, fed back

    Odometry() : um_per_tick_m(0), um_per_tick_shift(0), mdeg_per_diff_m(0), mdeg_per_diff_shift(0) {
        reset(0, 0);
    }

    // The factors as drive_geometry.h computed them (it refuses what cannot be held).
    void configure(int16_t um_m, uint8_t um_shift, int16_t mdeg_m, uint8_t mdeg_shift) {
        um_per_tick_m = um_m;
        um_per_tick_shift = um_shift;
        mdeg_per_diff_m = mdeg_m;
        mdeg_per_diff_shift = mdeg_shift;
    }

    void reset(int32_t left_ticks, int32_t right_ticks) {
        last_left = left_ticks;
        last_right = right_ticks;
        x_um = 0;
        y_um = 0;
        heading_mdeg = 0;
        wrapped_mdeg = 0;
        heading_residual = 0;
    }

    // Per tick, so shaped for the AVR (the same integers as odometry.py):
    // products on the 16 x 16 path where the factors fit, the trigonometry's
    // sign apart from its magnitude, and the pose steps' rounding by 14 bits
    // a high word (mul_q14).
    static const int32_t POSITION_LIMIT_UM = ((int32_t)1 << 30) - 1;

    // clamp32(value, -limit, limit), inline: the update runs in every control
    // tick (out of line it costs the tick ~270 cycles, and saves 172 B).
    static inline int32_t within(int32_t value, int32_t limit) {
        return clamp32(value, -limit, limit);
    }

    void update(int32_t left_ticks, int32_t right_ticks) {
        const int32_t left_delta = within(wrap_diff(left_ticks, last_left), WHEEL_DELTA_LIMIT);
        const int32_t right_delta = within(wrap_diff(right_ticks, last_right), WHEEL_DELTA_LIMIT);
        last_left = left_ticks;
        last_right = right_ticks;
        if (left_delta == 0 && right_delta == 0) return;
        const uint8_t shift = mdeg_per_diff_shift;
        const int32_t scaled = (right_delta - left_delta) * mdeg_per_diff_m + heading_residual;
        int32_t step_mdeg = shift ? round_shift(scaled, shift) : scaled;
        heading_residual = scaled - (int32_t)shift_left_u32((uint32_t)step_mdeg, shift);
        step_mdeg = within(step_mdeg, MDEG_HALF_TURN);
        // heading_mdeg is the heading turned since the reset (STATUS reports two
        // turns as 720000); the trigonometry uses it wrapped.
        heading_mdeg = within(heading_mdeg + step_mdeg, HEADING_LIMIT_MDEG);
        const int32_t old = wrapped_mdeg;
        wrapped_mdeg = wrap_mdeg(old + step_mdeg);
        const int32_t centre_um = within(
            round_shift((left_delta + right_delta) * um_per_tick_m, (uint8_t)(um_per_tick_shift + 1)),
            CENTRE_STEP_LIMIT_UM);
        if (centre_um == 0) return;
        const int32_t middle = wrap_mdeg(step_mdeg ? old + round_shift_by<1>(step_mdeg) : old);
        const bool backward = centre_um < 0;
        const uint16_t centre = (uint16_t)(backward ? -centre_um : centre_um);  // <= 2**15
        const int32_t dx = mul_q14(centre, cos_as_sin_mdeg(middle));
        const int32_t dy = mul_q14(centre, middle);
        x_um = within(x_um + (backward ? -dx : dx), POSITION_LIMIT_UM);
        y_um = within(y_um + (backward ? -dy : dy), POSITION_LIMIT_UM);
    }

};

}  // namespace alex_uno
#endif
