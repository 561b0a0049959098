// IEEE-754 binary64 arithmetic in integers, for configuration time only.
//
// shared/drive/ turns the SET_PARAMS geometry into integer factors with
// CPython floats (DriveGeometry, Odometry.configure, DriveBrain.configure):
// pi * d / tpr, 1 / that, mantissa_shift, round(). The firmware must pick the
// very same mantissas and shifts, and exact real arithmetic would not: where a
// value sits on a rounding tie (ticks per degree is rational, pi cancels), the
// double's own rounding decides. avr-gcc's double is 32 bits, so this header
// does what CPython's double does, bit for bit: multiply and divide of
// non-negative finite normal numbers, rounded to nearest, ties to even, and
// fixed.py's conversions. No control step uses it; SET_PARAMS and power_on do.
//
// The mantissa is a little-endian byte string worked on by short byte loops,
// never inlined: avr-gcc's 64-bit arithmetic took 4.7 KB of flash for the same
// job. Hardware-free, no heap, no float; tests/test_firmware_drive.py checks
// every operation against CPython on random operands.
#ifndef ALEX_SOFT_DOUBLE_H
#define ALEX_SOFT_DOUBLE_H
#include <stdint.h>
#include "drive_fixed.h"
#include "progmem.h"

namespace alex_uno {

static const uint8_t SD_BYTES = 7;   // 53 bits: bit 52 (byte 6, 0x10) is the leading one
static const uint8_t SD_BITS = 53;
static const int32_t SD_INT_MAX = 0x7FFFFFFF;

// value = m * 2**e, with m == 0 or 2**52 <= m < 2**53. Non-negative only: the
// configuration never forms a negative value.
struct SoftDouble {
    uint8_t m[SD_BYTES];
    int16_t e;
};

// -- byte-string helpers (n bytes, little-endian; bit indices < 128) ----------------
ALEX_CONFIG_CODE bool mp_bit(const uint8_t *x, uint8_t i) { return (x[i >> 3] >> (i & 7)) & 1; }

// Whether any of bits 0 .. i-1 is set.
ALEX_CONFIG_CODE bool mp_any_below(const uint8_t *x, uint8_t i) {
    uint8_t any = (i & 7) ? (uint8_t)(x[i >> 3] & ((1u << (i & 7)) - 1)) : 0;
    for (uint8_t k = 0; k < (i >> 3); ++k) any |= x[k];
    return any != 0;
}

// The index of the highest set bit + 1 (0: none): the top nonzero byte, then its bits.
ALEX_CONFIG_CODE uint8_t mp_bit_length(const uint8_t *x, uint8_t n) {
    for (uint8_t k = n; k; --k) {
        uint8_t b = x[k - 1];
        if (!b) continue;
        uint8_t length = (uint8_t)(8 * (k - 1));
        for (; b; b >>= 1) ++length;
        return length;
    }
    return 0;
}

ALEX_CONFIG_CODE void mp_zero(uint8_t *x, uint8_t n) {
    for (uint8_t k = 0; k < n; ++k) x[k] = 0;
}

// x <<= 1 and x >>= 1.
ALEX_CONFIG_CODE void mp_shl1(uint8_t *x, uint8_t n) {
    uint8_t carry = 0;
    for (uint8_t k = 0; k < n; ++k) {
        const uint8_t b = x[k];
        x[k] = (uint8_t)((b << 1) | carry);
        carry = (uint8_t)(b >> 7);
    }
}

ALEX_CONFIG_CODE void mp_shr1(uint8_t *x, uint8_t n) {
    uint8_t carry = 0;
    for (uint8_t k = n; k; --k) {
        const uint8_t b = x[k - 1];
        x[k - 1] = (uint8_t)((b >> 1) | carry);
        carry = (uint8_t)(b << 7);
    }
}

// x >>= s and x <<= s: whole bytes moved, then single bits.
ALEX_CONFIG_CODE void mp_shift_right(uint8_t *x, uint8_t n, uint8_t s) {
    const uint8_t bytes = (uint8_t)(s >> 3);
    for (uint8_t k = 0; k < n; ++k) x[k] = (uint8_t)(k + bytes) < n ? x[k + bytes] : 0;
    for (uint8_t b = 0; b < (s & 7); ++b) mp_shr1(x, n);
}

ALEX_CONFIG_CODE void mp_shift_left(uint8_t *x, uint8_t n, uint8_t s) {
    const uint8_t bytes = (uint8_t)(s >> 3);
    for (uint8_t k = n; k; --k) x[k - 1] = k - 1 >= bytes ? x[k - 1 - bytes] : 0;
    for (uint8_t b = 0; b < (s & 7); ++b) mp_shl1(x, n);
}

// x += y (y of ny <= nx bytes); x -= y when subtract (x >= y).
ALEX_CONFIG_CODE void mp_add(uint8_t *x, uint8_t nx, const uint8_t *y, uint8_t ny, bool subtract) {
    uint8_t carry = 0;
    for (uint8_t k = 0; k < nx; ++k) {
        const uint16_t term = (uint16_t)((k < ny ? y[k] : 0) + carry);
        const uint16_t sum = subtract ? (uint16_t)(x[k] - term) : (uint16_t)(x[k] + term);
        x[k] = (uint8_t)sum;
        carry = (uint8_t)(sum >> 8 ? 1 : 0);
    }
}

// -1, 0 or 1 as x <, ==, > y (n bytes each).
ALEX_CONFIG_CODE int8_t mp_compare(const uint8_t *x, const uint8_t *y, uint8_t n) {
    for (uint8_t k = n; k; --k)
        if (x[k - 1] != y[k - 1]) return x[k - 1] < y[k - 1] ? -1 : 1;
    return 0;
}

// -- doubles --------------------------------------------------------------------------
// The value buffer (n bytes) * 2**e, plus sticky (nonzero bits below the
// buffer), rounded to 53 bits, ties to even, into x. buffer is consumed.
ALEX_CONFIG_CODE void sd_round_into(SoftDouble &x, uint8_t *buffer, uint8_t n, int16_t e,
                                    bool sticky) {
    uint8_t length = mp_bit_length(buffer, n);
    if (length > SD_BITS) {
        const uint8_t s = (uint8_t)(length - SD_BITS);
        const bool round_bit = mp_bit(buffer, (uint8_t)(s - 1));
        sticky = sticky || mp_any_below(buffer, (uint8_t)(s - 1));
        mp_shift_right(buffer, n, s);
        e = (int16_t)(e + s);
        if (round_bit && (sticky || (buffer[0] & 1))) {
            const uint8_t one = 1;
            mp_add(buffer, n, &one, 1, false);
            if (buffer[6] >> 5) {  // carried up to 2**53
                mp_shr1(buffer, n);
                ++e;
            }
        }
    } else if (length) {
        // fewer bits: exact (no sticky then)
        mp_shift_left(buffer, n, (uint8_t)(SD_BITS - length));
        e = (int16_t)(e - (SD_BITS - length));
    } else {
        e = 0;
    }
    for (uint8_t k = 0; k < SD_BYTES; ++k) x.m[k] = buffer[k];
    x.e = e;
}

ALEX_CONFIG_CODE void sd_set_u32(SoftDouble &x, uint32_t v) {
    uint8_t buffer[SD_BYTES];
    for (uint8_t k = 0; k < SD_BYTES; ++k) buffer[k] = k < 4 ? (uint8_t)(v >> (8 * k)) : 0;
    sd_round_into(x, buffer, SD_BYTES, 0, false);
}

// From the IEEE bits of a positive normal double, little-endian, in flash
// (drive_config.h holds CPython's constants so, e.g. math.pi).
ALEX_CONFIG_CODE void sd_set_bits(SoftDouble &x, const uint8_t *bits) {
    for (uint8_t k = 0; k < 6; ++k) x.m[k] = ALEX_READ_BYTE(bits + k);
    const uint8_t b6 = ALEX_READ_BYTE(bits + 6), b7 = ALEX_READ_BYTE(bits + 7);
    x.m[6] = (uint8_t)((b6 & 0x0F) | 0x10);
    x.e = (int16_t)((((b7 & 0x7F) << 4) | (b6 >> 4)) - 1075);
}

// The IEEE bits of x (0.0 for 0), little-endian: what the host tests print.
static inline void sd_get_bits(const SoftDouble &x, uint8_t *bits) {
    for (uint8_t k = 0; k < 8; ++k) bits[k] = 0;
    if (x.m[6] == 0) return;
    for (uint8_t k = 0; k < 6; ++k) bits[k] = x.m[k];
    const uint16_t biased = (uint16_t)(x.e + 1075);
    bits[6] = (uint8_t)((x.m[6] & 0x0F) | (biased << 4));
    bits[7] = (uint8_t)(biased >> 4);
}

static inline bool sd_is_zero(const SoftDouble &x) { return x.m[6] == 0; }

// x * 2**n, exact (no overflow or underflow in the configuration's ranges).
static inline void sd_scale2(SoftDouble &x, int16_t n) {
    if (!sd_is_zero(x)) x.e = (int16_t)(x.e + n);
}

// a *= b: the exact product (< 2**106), byte by byte on the 8 x 8 multiplier, then rounded.
ALEX_CONFIG_CODE void sd_mul(SoftDouble &a, const SoftDouble &b) {
    uint8_t product[2 * SD_BYTES];
    mp_zero(product, 2 * SD_BYTES);
    for (uint8_t i = 0; i < SD_BYTES; ++i) {
        uint8_t carry = 0;
        for (uint8_t j = 0; j < SD_BYTES; ++j) {
            const uint16_t t = (uint16_t)(product[i + j] + (uint16_t)a.m[i] * b.m[j] + carry);
            product[i + j] = (uint8_t)t;
            carry = (uint8_t)(t >> 8);
        }
        product[i + SD_BYTES] = carry;
    }
    sd_round_into(a, product, 2 * SD_BYTES, (int16_t)(a.e + b.e), false);
}

// a /= b (b != 0): floor(a.m * 2**63 / b.m), in [2**62, 2**64), by long
// division, then rounded with the remainder as sticky. The one loop that runs
// long (64 steps, 9 divisions a configuration) works on uint64 in registers:
// ~60 cycles a step where the byte strings took ~650.
ALEX_CONFIG_CODE uint64_t sd_mantissa64(const SoftDouble &x) {
    uint64_t v = 0;
    for (uint8_t k = SD_BYTES; k; --k) v = (v << 8) | x.m[k - 1];
    return v;
}

ALEX_CONFIG_CODE void sd_div(SoftDouble &a, const SoftDouble &b) {
    if (sd_is_zero(a)) return;
    uint64_t remainder = sd_mantissa64(a), quotient = 0;
    const uint64_t divisor = sd_mantissa64(b);
    for (uint8_t i = 0; i < 64; ++i) {
        quotient <<= 1;
        if (remainder >= divisor) {
            remainder -= divisor;
            quotient |= 1;
        }
        remainder <<= 1;  // < 2 * divisor < 2**55
    }
    uint8_t buffer[8];
    for (uint8_t k = 0; k < 8; ++k) {
        buffer[k] = (uint8_t)quotient;
        quotient >>= 8;
    }
    sd_round_into(a, buffer, 8, (int16_t)(a.e - b.e - 63), remainder != 0);
}

// a *= v and a /= v for an integer v: CPython converts v to a double exactly.
ALEX_CONFIG_CODE void sd_mul_u32(SoftDouble &a, uint32_t v) {
    SoftDouble t;
    sd_set_u32(t, v);
    sd_mul(a, t);
}

ALEX_CONFIG_CODE void sd_div_u32(SoftDouble &a, uint32_t v) {
    SoftDouble t;
    sd_set_u32(t, v);
    sd_div(a, t);
}

// -1, 0 or 1 as x <, ==, > v.
ALEX_CONFIG_CODE int8_t sd_compare_u32(const SoftDouble &x, uint32_t v) {
    SoftDouble t;
    sd_set_u32(t, v);
    if (sd_is_zero(x) || sd_is_zero(t)) return sd_is_zero(x) == sd_is_zero(t) ? 0 : (sd_is_zero(t) ? 1 : -1);
    if (x.e != t.e) return x.e < t.e ? -1 : 1;
    return mp_compare(x.m, t.m, SD_BYTES);
}

// floor(x * 2**bits + 1/2), and whether x * 2**bits lies exactly halfway
// between two integers; saturated at 2**31 - 1 (only ever compared with a
// limit then).
ALEX_CONFIG_CODE int32_t sd_round_half_up(const SoftDouble &x, int16_t bits, bool &tie) {
    tie = false;
    if (sd_is_zero(x)) return 0;
    const int16_t shift = (int16_t)(-x.e - bits);  // x * 2**bits = m / 2**shift
    if (shift <= 0) return SD_INT_MAX;              // >= 2**52
    if (shift > SD_BITS) return 0;                  // < 1/2
    const uint8_t h = (uint8_t)(shift - 1);         // the half's bit
    uint8_t buffer[SD_BYTES + 1], half[SD_BYTES + 1];
    mp_zero(half, SD_BYTES + 1);
    for (uint8_t k = 0; k < SD_BYTES; ++k) buffer[k] = x.m[k];
    buffer[SD_BYTES] = 0;
    tie = mp_bit(buffer, h) && !mp_any_below(buffer, h);
    half[h >> 3] = (uint8_t)(1u << (h & 7));
    mp_add(buffer, SD_BYTES + 1, half, SD_BYTES + 1, false);
    mp_shift_right(buffer, SD_BYTES + 1, (uint8_t)shift);
    if (buffer[4] | buffer[5] | buffer[6] | buffer[7] | (buffer[3] & 0x80)) return SD_INT_MAX;
    return (int32_t)((uint32_t)buffer[0] | ((uint32_t)buffer[1] << 8) | ((uint32_t)buffer[2] << 16)
                     | ((uint32_t)buffer[3] << 24));
}

// Python's round(x) for a float: to nearest, ties to even.
ALEX_CONFIG_CODE int32_t sd_round_even(const SoftDouble &x) {
    bool tie;
    const int32_t whole = sd_round_half_up(x, 0, tie);
    return tie && (whole & 1) ? whole - 1 : whole;  // a tie went up to odd: even is below
}

// shared/fixed.py to_fixed(x, bits) for x >= 0: int(x * 2**bits + 0.5), with
// the double's rounding of the sum. Writing y = x * 2**bits (exact), that is
// floor(y + 0.5) for y >= 0.5 (the sum is exact, or rounds within the integer
// it lies in); below, the sum rounds up to 1.0 only for y = 0.5 - 2**-54, the
// one double in [0.25, 0.5) with a 53-bit mantissa of all ones.
ALEX_CONFIG_CODE int32_t sd_to_fixed(const SoftDouble &x, int16_t bits) {
    if (!sd_is_zero(x) && -x.e - bits == SD_BITS + 1) {
        uint8_t all_ones = x.m[6] == 0x1F;
        for (uint8_t k = 0; k < 6; ++k) all_ones &= x.m[k] == 0xFF;
        return all_ones;
    }
    bool tie;
    return sd_round_half_up(x, bits, tie);
}

// shared/fixed.py mantissa_shift(x, mantissa_bits, max_shift) for x >= 0: the
// largest shift <= max_shift with to_fixed(x, shift) < 2**mantissa_bits, and
// that mantissa; false where mantissa_shift raises (no shift fits).
ALEX_CONFIG_CODE bool sd_mantissa_shift(const SoftDouble &x, uint8_t mantissa_bits,
                                        uint8_t max_shift, int32_t &mantissa, uint8_t &shift) {
    const int32_t limit = (int32_t)1 << mantissa_bits;
    // mantissa_shift's loop stops at the first s with to_fixed(x, s + 1) >=
    // limit; to_fixed(x, k) does not decrease with k, so that s is found by
    // bisection: 4 conversions for max_shift 15 rather than up to 16.
    uint8_t s = 0;
    if (!sd_is_zero(x)) {
        uint8_t low = 0, high = max_shift;  // the answer lies in [low, high]
        while (low < high) {
            const uint8_t mid = (uint8_t)((low + high + 1) >> 1);
            if (sd_to_fixed(x, mid) < limit) low = mid;
            else high = (uint8_t)(mid - 1);
        }
        s = low;
    }
    const int32_t m = sd_to_fixed(x, s);
    if (m >= limit) return false;
    mantissa = m;
    shift = s;
    return true;
}

}  // namespace alex_uno
#endif
