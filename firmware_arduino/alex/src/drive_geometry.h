// The brain's configuration: from the SET_PARAMS geometry to the integer
// factors its control steps multiply by. A port of shared/drive/geometry.py:
// each factor is an exact ratio of the parameters (its constant part from
// drive_config.h's GEOMETRY_RATIOS, generated from geometry.RATIOS), made
// mantissa / 2**shift by the same rounding, so the mantissas, shifts and
// refusals are the very same. No floating point and no 64-bit division: a
// long division one quotient bit at a time.
// Configuration time only (SET_PARAMS, power_on).
#ifndef ALEX_DRIVE_GEOMETRY_H
#define ALEX_DRIVE_GEOMETRY_H
#include <stdint.h>
#include "drive_config.h"
#include "drive_fixed.h"
#include "drive_types.h"

namespace alex_uno {

// A factor as mantissa / 2**shift (shared/fixed.py mul_shift's operands).
struct Factor {
    int16_t m;
    uint8_t shift;
};

// Everything DriveBrain.configure derives from the parameters, indexed by
// drive_config.h's F_* and A_* (geometry.RATIOS' names).
struct DriveFactors {
    Factor factor[N_FACTORS];
    int32_t accel_q10[N_ACCELS];
};

// An unsigned 64-bit integer: geometry.py's bounds keep every value below
// 2**62. avr-gcc calls a helper for each 64-bit addition, subtraction and
// comparison, with the operands moved through memory (~150 cycles a quotient
// bit), so the division works on 32-bit halves that stay in registers; a
// SET_PARAMS pass then ends within a millisecond (docs/firmware.md, "One loop
// pass"), where the library's 64-bit division alone takes thousands of
// cycles a call.
typedef uint64_t Wide;

// Its halves, low first (the AVR and the host test are little-endian).
union WideHalves {
    Wide w;
    uint32_t half[2];
};

// w * v, for a product below 2**62: w's high half times v is then below
// 2**30, so its 32-bit product is exact; the low half's is one 32 x 32 ->
// 64-bit multiplication.
ALEX_CONFIG_CODE Wide wide_multiply(Wide w, uint32_t v) {
    WideHalves in, product;
    in.w = w;
    product.w = (Wide)in.half[0] * v;
    product.half[1] += in.half[1] * v;
    return product.w;
}

// A quotient developed one bit at a time, numerator / den = q + r / den and
// then, bit by bit, numerator * 2**s / den: a restoring division against the
// divisor aligned once under the numerator, aligned = den * 2**k, where the
// remainder, scaled_r = r * 2**k, doubles after each bit. So no step shifts
// right, and the remainder is 0 exactly when scaled_r is. scaled_r < aligned
// < 2**62: doubling it cannot overflow.
struct LongDivision {
    uint32_t aligned_high, aligned_low;
    uint32_t r_high, r_low;
    uint32_t q;
};

// Develops up to max_bits more quotient bits (q becomes that of the dividend
// times 2**bits), stopping after the bit that makes q >= stop_at; returns
// how many it developed.
ALEX_CONFIG_CODE uint8_t develop(LongDivision &d, uint8_t max_bits, uint32_t stop_at) {
    const uint32_t a_high = d.aligned_high, a_low = d.aligned_low;
    uint32_t r_high = d.r_high, r_low = d.r_low, q = d.q;
    uint8_t bits = 0;
    while (bits < max_bits) {
        ++bits;
        q <<= 1;
        if (r_high > a_high || (r_high == a_high && r_low >= a_low)) {  // r >= aligned
            r_high -= a_high + (r_low < a_low ? 1 : 0);
            r_low -= a_low;
            q |= 1;
        }
        r_high += r_high + ((int32_t)r_low < 0 ? 1 : 0);  // r += r
        r_low += r_low;
        if (q >= stop_at) break;
    }
    d.r_high = r_high;
    d.r_low = r_low;
    d.q = q;
    return bits;
}

// The integer part, if below 2**limit_bits (false otherwise): den is aligned
// under the numerator, then one quotient bit per step.
ALEX_CONFIG_CODE bool long_divide(Wide numerator, Wide den, uint8_t limit_bits,
                                  LongDivision &d) {
    WideHalves n, a;
    n.w = numerator;
    a.w = den;
    uint32_t a_high = a.half[1], a_low = a.half[0];
    const uint32_t n_high = n.half[1], n_low = n.half[0];
    uint8_t bits = 1;  // of the quotient
    // aligned <= numerator < 2**62 while this runs: doubling cannot overflow
    for (;;) {
        const uint32_t twice_high = a_high + a_high + ((int32_t)a_low < 0 ? 1 : 0);
        const uint32_t twice_low = a_low + a_low;
        if (twice_high > n_high || (twice_high == n_high && twice_low > n_low)) break;
        if (bits == limit_bits) return false;  // the quotient has more bits
        a_high = twice_high;
        a_low = twice_low;
        ++bits;
    }
    d.aligned_high = a_high;
    d.aligned_low = a_low;
    d.r_high = n_high;
    d.r_low = n_low;
    d.q = 0;
    develop(d, bits, UINT32_MAX);  // q < 2**31: it never stops early
    return true;
}

// q + the next quotient bit, as (2q + bit + 1) / 2 of the q with that bit
// (the rounding half up of geometry.round_ratio), without overflow.
static inline uint32_t rounded(uint32_t q) { return (q >> 1) + (q & 1); }

// geometry.ratio_factor: the largest shift <= 15 whose rounded mantissa stays
// below 2**15; false where it raises ConfigError. With q that of the
// numerator times 2**(shift + 1), the mantissa is rounded(q) < 2**15 while
// q < 2**16 - 1: the bits are developed up to that.
ALEX_CONFIG_CODE bool ratio_factor(Wide numerator, Wide den, Factor &out) {
    LongDivision d;
    if (numerator == 0 || !long_divide(numerator, den, FACTOR_BITS, d))
        return false;
    const uint32_t too_large = (1UL << (FACTOR_BITS + 1)) - 1;
    const uint8_t bits = develop(d, FACTOR_MAX_SHIFT + 1, too_large);
    uint32_t q = d.q;
    uint8_t shift = bits - 1;
    if (q >= too_large) {  // the last bit is one too many
        if (bits == 1) return false;  // even shift 0's mantissa is too large
        q >>= 1;
        --shift;
    }
    out.m = (int16_t)rounded(q);
    out.shift = shift;
    return true;
}

// geometry.acceleration_q10: rounded, at least 1, at most ACCEL_LIMIT_Q10.
ALEX_CONFIG_CODE int32_t acceleration_q10(Wide numerator, Wide den) {
    LongDivision d;
    if (!long_divide(numerator, den, 31, d)) return ACCEL_LIMIT_Q10;
    develop(d, 1, UINT32_MAX);
    const uint32_t v = rounded(d.q);
    if (v > (uint32_t)ACCEL_LIMIT_Q10) return ACCEL_LIMIT_Q10;
    return v < 1 ? 1 : (int32_t)v;
}

// geometry.py's UM_PER_TICK_RANGE check, low <= numerator / den <= high, on
// the quotient and its remainder (high < 2**14).
ALEX_CONFIG_CODE bool within_um_per_tick_range(Wide numerator, Wide den) {
    static_assert(UM_PER_TICK_HIGH < (1 << 14), "the quotient is developed to 14 bits");
    LongDivision d;
    if (!long_divide(numerator, den, 14, d)) return false;
    const bool exact = (d.r_high | d.r_low) == 0;
    return d.q >= (uint32_t)UM_PER_TICK_LOW
        && (d.q < (uint32_t)UM_PER_TICK_HIGH || (d.q == (uint32_t)UM_PER_TICK_HIGH && exact));
}

// Constant times the parameters a mask selects (geometry._product).
ALEX_CONFIG_CODE Wide ratio_product(uint32_t constant, uint8_t mask, const uint32_t *parameters) {
    Wide w = constant;
    for (uint8_t bit = 0; bit < PARAMETER_BITS; ++bit, mask >>= 1)
        if (mask & 1) w = wide_multiply(w, parameters[bit]);
    return w;
}

// geometry.DriveFactors over GEOMETRY_RATIOS: false where it raises
// ConfigError (SET_PARAMS is NACKed, nothing changes). accel_mm_s2 and
// turn_accel_deg_s2 are DriveSettings'.
ALEX_CONFIG_CODE bool compute_factors(const DriveParams &p, int16_t accel_mm_s2,
                                      int16_t turn_accel_deg_s2, DriveFactors &out) {
    if (p.wheel_diameter_um == 0 || p.track_um == 0 || p.ticks_per_rev == 0) return false;
    const uint32_t parameters[PARAMETER_BITS] = {
        p.wheel_diameter_um, p.track_um, p.ticks_per_rev,
        accel_mm_s2 > 0 ? (uint32_t)accel_mm_s2 : 0u,
        turn_accel_deg_s2 > 0 ? (uint32_t)turn_accel_deg_s2 : 0u};
    for (uint8_t i = 0; i < N_RATIOS; ++i) {
        const GeometryRatio *ratio = &GEOMETRY_RATIOS[i];
        const Wide numerator = ratio_product(ALEX_READ_DWORD(&ratio->numerator),
                                             ALEX_READ_BYTE(&ratio->numerator_parameters),
                                             parameters);
        const Wide den = ratio_product(ALEX_READ_DWORD(&ratio->denominator),
                                       ALEX_READ_BYTE(&ratio->denominator_parameters), parameters);
        const uint8_t kind = ALEX_READ_BYTE(&ratio->kind);
        if (kind == KIND_ACCEL) {
            out.accel_q10[i - N_FACTORS] = acceleration_q10(numerator, den);
            continue;
        }
        if (kind == KIND_UM_PER_TICK && !within_um_per_tick_range(numerator, den)) return false;
        Factor &f = out.factor[i];
        if (!ratio_factor(numerator, den, f)) return false;
        if (kind == KIND_DISTANCE && f.m < MIN_KINEMATICS_MANTISSA) return false;
    }
    return true;
}

}  // namespace alex_uno
#endif
