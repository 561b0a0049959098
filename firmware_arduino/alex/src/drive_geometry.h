// The brain's configuration: from the SET_PARAMS geometry to the integer
// factors its control steps multiply by. A port of shared/drive/geometry.py:
// each factor is an exact ratio of the parameters (its constant part from
// drive_config.h's GEOMETRY_RATIOS, generated from geometry.RATIOS), made
// mantissa / 2**shift by the same rounding, so the mantissas, shifts and
// refusals are the very same. No floating point and no 64-bit arithmetic: a
// long division one quotient bit at a time over byte-wide integers.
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

// An unsigned 64-bit integer as 8 bytes, little-endian, worked on in byte
// loops: avr-gcc expands each 64-bit operation inline at great length, and
// these run only when the robot is configured. geometry.py's bounds keep
// every value below 2**62.
struct Wide {
    uint8_t b[8];
};

ALEX_CONFIG_CODE Wide wide_of(uint32_t v) {
    Wide w;
    for (uint8_t i = 0; i < 8; ++i, v >>= 8) w.b[i] = (uint8_t)v;
    return w;
}

ALEX_CONFIG_CODE bool wide_is_zero(const Wide &w) {
    uint8_t any = 0;
    for (uint8_t i = 0; i < 8; ++i) any |= w.b[i];
    return any == 0;
}

// w *= v, byte by byte.
ALEX_CONFIG_CODE void wide_multiply(Wide &w, uint32_t v) {
    Wide product = wide_of(0);
    for (uint8_t i = 0; i < 4; ++i, v >>= 8) {
        uint16_t carry = 0;
        for (uint8_t j = 0; i + j < 8; ++j) {
            const uint16_t t = (uint16_t)((uint16_t)w.b[j] * (uint8_t)v) + product.b[i + j] + carry;
            product.b[i + j] = (uint8_t)t;
            carry = t >> 8;
        }
    }
    w = product;
}

ALEX_CONFIG_CODE bool wide_at_least(const Wide &a, const Wide &b) {
    for (uint8_t i = 8; i-- > 0;)
        if (a.b[i] != b.b[i]) return a.b[i] > b.b[i];
    return true;
}

ALEX_CONFIG_CODE void wide_subtract(Wide &a, const Wide &b) {
    uint8_t borrow = 0;
    for (uint8_t i = 0; i < 8; ++i) {
        const int16_t t = (int16_t)a.b[i] - b.b[i] - borrow;
        a.b[i] = (uint8_t)t;
        borrow = t < 0 ? 1 : 0;
    }
}

ALEX_CONFIG_CODE void wide_double(Wide &w) {
    uint8_t carry = 0;
    for (uint8_t i = 0; i < 8; ++i) {
        const uint8_t out = (uint8_t)(w.b[i] >> 7);
        w.b[i] = (uint8_t)(w.b[i] << 1 | carry);
        carry = out;
    }
}

ALEX_CONFIG_CODE void wide_halve(Wide &w) {
    uint8_t carry = 0;
    for (uint8_t i = 8; i-- > 0;) {
        const uint8_t out = (uint8_t)(w.b[i] & 1);
        w.b[i] = (uint8_t)(w.b[i] >> 1 | carry << 7);
        carry = out;
    }
}

// A quotient developed one bit at a time: numerator / den = q + r / den, and
// then, bit by bit, numerator * 2**s / den.
struct LongDivision {
    Wide den;
    Wide r;
    uint32_t q;
};

// The integer part, if below 2**limit_bits (false otherwise): den is shifted
// up under the numerator, then one quotient bit per halving, so the loop runs
// once per quotient bit rather than once per numerator bit.
ALEX_CONFIG_CODE bool long_divide(const Wide &numerator, const Wide &den, uint8_t limit_bits,
                                  LongDivision &d) {
    d.den = den;
    d.r = numerator;
    d.q = 0;
    Wide shifted = den;
    uint8_t bits = 1;  // of the quotient
    for (;;) {
        Wide twice = shifted;
        wide_double(twice);
        if (!wide_at_least(d.r, twice)) break;
        if (bits == limit_bits) return false;  // the quotient has more bits
        shifted = twice;
        ++bits;
    }
    for (;;) {
        d.q <<= 1;
        if (wide_at_least(d.r, shifted)) {
            wide_subtract(d.r, shifted);
            d.q |= 1;
        }
        if (--bits == 0) return true;
        wide_halve(shifted);
    }
}

// The next quotient bit: q, r of twice the dividend.
ALEX_CONFIG_CODE uint8_t next_quotient_bit(LongDivision &d) {
    wide_double(d.r);  // r < den < 2**62: nothing shifts out
    const uint8_t bit = wide_at_least(d.r, d.den) ? 1 : 0;
    if (bit) wide_subtract(d.r, d.den);
    d.q = d.q << 1 | bit;
    return bit;
}

// geometry.ratio_factor: the largest shift <= 15 whose rounded mantissa stays
// below 2**15; false where it raises ConfigError. A mantissa rounded half up
// is q plus the next quotient bit.
ALEX_CONFIG_CODE bool ratio_factor(const Wide &numerator, const Wide &den, Factor &out) {
    LongDivision d;
    if (wide_is_zero(numerator) || !long_divide(numerator, den, FACTOR_BITS, d))
        return false;
    uint32_t floor = d.q;
    uint32_t mantissa = floor + next_quotient_bit(d);
    if (mantissa >> FACTOR_BITS) return false;
    uint8_t shift = 0;
    while (shift < FACTOR_MAX_SHIFT) {
        floor = d.q;  // of the numerator times 2**(shift + 1)
        const uint32_t next_mantissa = floor + next_quotient_bit(d);
        if (next_mantissa >> FACTOR_BITS) break;
        mantissa = next_mantissa;
        ++shift;
    }
    out.m = (int16_t)mantissa;
    out.shift = shift;
    return true;
}

// geometry.acceleration_q10: rounded, at least 1, at most ACCEL_LIMIT_Q10.
ALEX_CONFIG_CODE int32_t acceleration_q10(const Wide &numerator, const Wide &den) {
    LongDivision d;
    if (!long_divide(numerator, den, 31, d)) return ACCEL_LIMIT_Q10;
    const uint32_t floor = d.q;
    const uint32_t v = floor + next_quotient_bit(d);
    if (v > (uint32_t)ACCEL_LIMIT_Q10) return ACCEL_LIMIT_Q10;
    return v < 1 ? 1 : (int32_t)v;
}

// geometry.py's UM_PER_TICK_RANGE check, low <= numerator / den <= high, on
// the quotient and its remainder (high < 2**14).
ALEX_CONFIG_CODE bool within_um_per_tick_range(const Wide &numerator, const Wide &den) {
    static_assert(UM_PER_TICK_HIGH < (1 << 14), "the quotient is developed to 14 bits");
    LongDivision d;
    if (!long_divide(numerator, den, 14, d)) return false;
    return d.q >= (uint32_t)UM_PER_TICK_LOW
        && (d.q < (uint32_t)UM_PER_TICK_HIGH || (d.q == (uint32_t)UM_PER_TICK_HIGH && wide_is_zero(d.r)));
}

// Constant times the parameters a mask selects (geometry._product).
ALEX_CONFIG_CODE Wide ratio_product(uint32_t constant, uint8_t mask, const uint32_t *parameters) {
    Wide w = wide_of(constant);
    for (uint8_t bit = 0; bit < PARAMETER_BITS; ++bit, mask >>= 1)
        if (mask & 1) wide_multiply(w, parameters[bit]);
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
