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
#include "fixed_uno.h"
#include "progmem.h"

namespace alex_uno {

// |sin| of an angle in mdeg within [0, 180000], as Q14 (0..16384): odometry.py's
// sin_q14 on the magnitude, every step on the 16 x 16 path or on 16-bit words.
static inline uint16_t sin_q14_magnitude(uint32_t mdeg) {
    static_assert(TABLE_POS_PER_MDEG_SHIFT == 9, "the table position's bits are read at fixed places");
    static_assert(TABLE_POS_PER_MDEG_M * 8 < 65536
                  && (uint64_t)90000 * (TABLE_POS_PER_MDEG_M * 8) < ((uint64_t)1 << 32)
                  && SIN_TABLE_STEPS == 256, "mdeg * M * 8 fits 32 bits, its top byte an index");
    if (mdeg > 90000) mdeg = MDEG_HALF_TURN - mdeg;
    // product = mdeg * M * 8 (< 2**32 for mdeg <= 90000), so that the table
    // position (mdeg * M >> 9) is its bits 12..31: the index (position >> 12)
    // its top byte, the fraction (position & 4095) its bits 12..23. mdeg does
    // not fit 16 bits (< 2**17): its low word on the inline 16 x 16 path, and
    // its bit 16 as m8 added to the product's high word.
    const uint16_t m8 = (uint16_t)(TABLE_POS_PER_MDEG_M * 8);
    uint32_t product = mul16u((uint16_t)mdeg, m8);
    if ((uint8_t)(mdeg >> 16) & 1u) product += (uint32_t)m8 << 16;
    // index <= 255 for mdeg <= 90000 (position <= 1048535): odometry.py's
    // index >= SIN_TABLE_STEPS case cannot occur here.
    const uint8_t index = (uint8_t)(product >> 24);
    // the fraction times 16, in a 16-bit word: (step * fraction + 2048) >> 12
    // is (step * fraction16 + 2**15) >> 16, the product's high word.
    const uint16_t fraction16 = (uint16_t)(product >> 8) & 0xFFF0u;
    const uint16_t low = ALEX_READ_WORD(&SIN_Q14[index]);
    const uint16_t high = ALEX_READ_WORD(&SIN_Q14[index + 1]);
    // The difference is >= 0 (sin rises on the quarter wave) and < 2**7.
    return (uint16_t)(low + mul7x16u_high_round((uint8_t)(high - low), fraction16));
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
    uint32_t t = mul16u(magnitude, q14) + 8192u;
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

// delta * mantissa for |delta| <= 2**15 (a sum or difference of two wheel
// deltas within +-2**14) and a mantissa >= 0 (drive_geometry.h's factors are
// positive): the magnitude on the inline 16 x 16 path, < 2**30.
ALEX_INLINE int32_t mul_delta(int32_t delta, int16_t mantissa) {
    const bool negative = delta < 0;
    const uint16_t magnitude = (uint16_t)(negative ? 0u - (uint32_t)delta : (uint32_t)delta);
    const int32_t product = (int32_t)mul16u(magnitude, (uint16_t)mantissa);
    return negative ? -product : product;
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
    // From the shifts (configure): 2**(shift - 1) and 2**shift - 1 of the
    // heading step, 2**um_per_tick_shift (the centre step's half), all < 2**16.
    uint16_t heading_half, heading_mask, centre_half;

    Odometry()
        : um_per_tick_m(0), um_per_tick_shift(0), mdeg_per_diff_m(0), mdeg_per_diff_shift(0),
          heading_half(0), heading_mask(0), centre_half(1) {
        reset(0, 0);
    }
    explicit Odometry(Blank) {}  // the owner sets the fields (DriveBrain::blank)

    // The factors as drive_geometry.h computed them (it refuses what cannot be held).
    void configure(int16_t um_m, uint8_t um_shift, int16_t mdeg_m, uint8_t mdeg_shift) {
        um_per_tick_m = um_m;
        um_per_tick_shift = um_shift;
        mdeg_per_diff_m = mdeg_m;
        mdeg_per_diff_shift = mdeg_shift;
        // shifts <= 15 (drive_geometry.h's FACTOR_MAX_SHIFT)
        const uint16_t heading_one = (uint16_t)(1u << mdeg_shift);
        heading_mask = (uint16_t)(heading_one - 1u);
        heading_half = heading_one >> 1;
        centre_half = (uint16_t)(1u << um_shift);
    }

    void reset(int32_t left_ticks, int32_t right_ticks) {
        last_left = left_ticks;
        last_right = right_ticks;
        // the pose, x_um to heading_residual (declared in this order for it): one byte loop
        for (uint8_t *b = (uint8_t *)&x_um; b != (uint8_t *)(&heading_residual + 1); ++b) *b = 0;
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
        // step = shr_round(scaled, shift) and the residual scaled - step * 2**shift,
        // on the magnitude u = |scaled| + 2**(shift - 1): the step is u >> shift,
        // the residual (u mod 2**shift) - 2**(shift - 1), a 16-bit mask (no
        // shift back); both take scaled's sign. shift 0: the step is scaled.
        const int32_t scaled = mul_delta(right_delta - left_delta, mdeg_per_diff_m) + heading_residual;
        const bool turned_right = scaled < 0;
        uint32_t u = (turned_right ? 0u - (uint32_t)scaled : (uint32_t)scaled) + heading_half;
        const int16_t rest = (int16_t)((uint16_t)u & heading_mask) - (int16_t)heading_half;
        u = shift_right_u32(u, mdeg_per_diff_shift);
        int32_t step_mdeg = turned_right ? -(int32_t)u : (int32_t)u;
        heading_residual = turned_right ? -rest : rest;
        step_mdeg = within(step_mdeg, MDEG_HALF_TURN);
        // heading_mdeg is the heading turned since the reset (STATUS reports two
        // turns as 720000); the trigonometry uses it wrapped.
        heading_mdeg = within(heading_mdeg + step_mdeg, HEADING_LIMIT_MDEG);
        const int32_t old = wrapped_mdeg;
        wrapped_mdeg = wrap_mdeg(old + step_mdeg);
        // shr_round((dl + dr) * um_per_tick_m, um_per_tick_shift + 1), as above
        const int32_t moved = mul_delta(left_delta + right_delta, um_per_tick_m);
        const bool back = moved < 0;
        const uint32_t centre_u = shift_right_u32((back ? 0u - (uint32_t)moved : (uint32_t)moved) + centre_half,
                                                  (uint8_t)(um_per_tick_shift + 1));
        const int32_t centre_um = within(back ? -(int32_t)centre_u : (int32_t)centre_u, CENTRE_STEP_LIMIT_UM);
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
