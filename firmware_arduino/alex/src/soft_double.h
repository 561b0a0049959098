// IEEE-754 binary64 arithmetic in integers, for configuration time only.
//
// shared/drive/ turns the SET_PARAMS geometry into integer factors with
// CPython floats (DriveGeometry, Odometry.configure, DriveBrain.configure):
// pi * d / tpr, 1 / that, mantissa_shift, round(). The firmware must pick the
// very same mantissas and shifts, and exact real arithmetic would not: where a
// value sits on a rounding tie (ticks per degree is rational, pi cancels), the
// double's own rounding decides. avr-gcc's double is 32 bits, so this header
// does what CPython's double does, bit for bit, with 64-bit integers: multiply,
// divide and add of non-negative finite normal numbers, rounded to nearest,
// ties to even. No control step uses it; SET_PARAMS and power_on do.
//
// Hardware-free, no heap, no float; tests/test_firmware_drive.py checks every
// operation against CPython on random operands.
#ifndef ALEX_SOFT_DOUBLE_H
#define ALEX_SOFT_DOUBLE_H
#include <stdint.h>

namespace alex_uno {

// value = m * 2**e, with m == 0 or 2**52 <= m < 2**53. Non-negative only: the
// configuration never forms a negative value.
struct SoftDouble {
    uint64_t m;
    int16_t e;
};

static const uint64_t SD_HIDDEN = (uint64_t)1 << 52;
static const uint8_t SD_BITS = 53;
static const int32_t SD_INT_MAX = 0x7FFFFFFF;

// From the bits of a positive normal double (drive_config.h holds CPython's
// constants so, e.g. math.pi).
static inline SoftDouble sd_from_bits(uint64_t bits) {
    SoftDouble r;
    r.m = (bits & (SD_HIDDEN - 1)) | SD_HIDDEN;
    r.e = (int16_t)((int16_t)((bits >> 52) & 0x7FF) - 1075);
    return r;
}

// The bits of a non-negative normal value (or of 0.0): what the host tests print.
static inline uint64_t sd_to_bits(SoftDouble x) {
    if (x.m == 0) return 0;
    return ((uint64_t)(uint16_t)(x.e + 1075) << 52) | (x.m & (SD_HIDDEN - 1));
}

// m * 2**e rounded to 53 bits, ties to even; sticky says that nonzero bits lie
// below m's last bit (they break a tie upwards).
static inline SoftDouble sd_round(uint64_t m, int16_t e, bool sticky) {
    SoftDouble r;
    if (m == 0) {
        r.m = 0;
        r.e = 0;
        return r;
    }
    uint8_t length = 0;
    for (uint64_t t = m; t; t >>= 1) ++length;
    if (length > SD_BITS) {
        const uint8_t shift = (uint8_t)(length - SD_BITS);
        const uint64_t rest = m & (((uint64_t)1 << shift) - 1);
        const uint64_t half = (uint64_t)1 << (shift - 1);
        m >>= shift;
        e = (int16_t)(e + shift);
        if (rest > half || (rest == half && (sticky || (m & 1)))) {
            ++m;
            if (m >> SD_BITS) {
                m >>= 1;
                ++e;
            }
        }
    } else {
        // Fewer bits than a double holds: exact (sticky is never set here).
        m <<= (SD_BITS - length);
        e = (int16_t)(e - (SD_BITS - length));
    }
    r.m = m;
    r.e = e;
    return r;
}

static inline SoftDouble sd_from_u32(uint32_t v) { return sd_round(v, 0, false); }

// x * 2**n, exact (no overflow or underflow in the configuration's ranges).
static inline SoftDouble sd_scale2(SoftDouble x, int16_t n) {
    if (x.m) x.e = (int16_t)(x.e + n);
    return x;
}

static inline SoftDouble sd_mul(SoftDouble a, SoftDouble b) {
    if (a.m == 0 || b.m == 0) return sd_from_u32(0);
    // The 106-bit product from 32-bit halves.
    const uint64_t a0 = a.m & 0xFFFFFFFFu, a1 = a.m >> 32;
    const uint64_t b0 = b.m & 0xFFFFFFFFu, b1 = b.m >> 32;
    const uint64_t p00 = a0 * b0;
    const uint64_t mid = a0 * b1 + a1 * b0 + (p00 >> 32);  // < 2**55
    const uint64_t low = (p00 & 0xFFFFFFFFu) | (mid << 32);
    const uint64_t high = a1 * b1 + (mid >> 32);          // the product's bits 64..105
    // Keep the top 64 bits (product >> 42); the rest only breaks ties.
    const uint64_t top = (high << 22) | (low >> 42);
    const bool sticky = (low & (((uint64_t)1 << 42) - 1)) != 0;
    return sd_round(top, (int16_t)(a.e + b.e + 42), sticky);
}

// a / b, b != 0.
static inline SoftDouble sd_div(SoftDouble a, SoftDouble b) {
    if (a.m == 0) return a;
    // floor(a.m * 2**63 / b.m), in [2**62, 2**64), by long division.
    uint64_t remainder = a.m, quotient = 0;
    for (uint8_t i = 0; i < 64; ++i) {
        quotient <<= 1;
        if (remainder >= b.m) {
            remainder -= b.m;
            quotient |= 1;
        }
        remainder <<= 1;
    }
    return sd_round(quotient, (int16_t)(a.e - b.e - 63), remainder != 0);
}

static inline SoftDouble sd_add(SoftDouble a, SoftDouble b) {
    if (a.m == 0) return b;
    if (b.m == 0) return a;
    if (a.e < b.e) {
        const SoftDouble t = a;
        a = b;
        b = t;
    }
    // 10 guard bits, then b aligned to a with what falls off kept as sticky.
    const uint64_t big = a.m << 10;
    uint64_t small = b.m << 10;
    const int16_t gap = (int16_t)(a.e - b.e);
    bool sticky = false;
    if (gap >= 64) {
        sticky = true;
        small = 0;
    } else if (gap > 0) {
        sticky = (small & (((uint64_t)1 << gap) - 1)) != 0;
        small >>= gap;
    }
    return sd_round(big + small, (int16_t)(a.e - 10), sticky);
}

// -1, 0 or 1 as a <, ==, > b.
static inline int8_t sd_compare(SoftDouble a, SoftDouble b) {
    if (a.m == 0 || b.m == 0) return a.m == b.m ? 0 : (a.m ? 1 : -1);
    if (a.e != b.e) return a.e < b.e ? -1 : 1;
    if (a.m != b.m) return a.m < b.m ? -1 : 1;
    return 0;
}

// int(x): truncation, saturated at 2**31 - 1 (only ever compared with a limit then).
static inline int32_t sd_trunc(SoftDouble x) {
    if (x.m == 0 || x.e <= -SD_BITS) return 0;
    if (x.e >= 0) return SD_INT_MAX;  // x >= 2**52
    const uint64_t whole = x.m >> (uint8_t)(-x.e);
    return whole > (uint64_t)SD_INT_MAX ? SD_INT_MAX : (int32_t)whole;
}

// Python's round(x) for a float: to nearest, ties to even.
static inline int32_t sd_round_even(SoftDouble x) {
    if (x.m == 0 || x.e < -SD_BITS) return 0;  // below 0.5
    if (x.e >= 0) return SD_INT_MAX;           // >= 2**52: beyond any use here
    const uint8_t shift = (uint8_t)(-x.e);
    uint64_t whole = x.m >> shift;
    const uint64_t rest = x.m & (((uint64_t)1 << shift) - 1);
    const uint64_t half = (uint64_t)1 << (shift - 1);
    if (rest > half || (rest == half && (whole & 1))) ++whole;
    return whole > (uint64_t)SD_INT_MAX ? SD_INT_MAX : (int32_t)whole;
}

// shared/fixed.py to_fixed(x, bits) for x >= 0: int(x * 2**bits + 0.5).
static inline int32_t sd_to_fixed(SoftDouble x, int16_t bits) {
    static const SoftDouble HALF = {SD_HIDDEN, -53};
    return sd_trunc(sd_add(sd_scale2(x, bits), HALF));
}

// shared/fixed.py mantissa_shift(x, mantissa_bits, max_shift) for x > 0: the
// largest shift <= max_shift with to_fixed(x, shift) < 2**mantissa_bits, and
// that mantissa; false where mantissa_shift raises (no shift fits).
static inline bool sd_mantissa_shift(SoftDouble x, uint8_t mantissa_bits, uint8_t max_shift,
                                     int32_t &mantissa, uint8_t &shift) {
    const int32_t limit = (int32_t)1 << mantissa_bits;
    if (x.m == 0) {
        mantissa = 0;
        shift = 0;
        return true;
    }
    uint8_t s = 0;
    while (s < max_shift && sd_to_fixed(x, (int16_t)(s + 1)) < limit) ++s;
    const int32_t m = sd_to_fixed(x, s);
    if (m >= limit) return false;
    mantissa = m;
    shift = s;
    return true;
}

}  // namespace alex_uno
#endif
