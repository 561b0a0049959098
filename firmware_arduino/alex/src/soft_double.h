// IEEE-754 binary64 arithmetic in integers, for configuration time only.
//
// shared/drive/ turns the SET_PARAMS geometry into integer factors with
// CPython floats (DriveGeometry, Odometry.configure, DriveBrain.configure):
// pi * d / tpr, 1 / that, mantissa_shift, round(). The firmware must pick the
// very same mantissas and shifts, and exact real arithmetic would not: where a
// value sits on a rounding tie (ticks per degree is rational, pi cancels), the
// double's own rounding decides. avr-gcc's double is 32 bits, so this header
// does what CPython's double does, bit for bit, with 64-bit integers: multiply
// and divide of non-negative finite normal numbers, rounded to nearest, ties to
// even, and fixed.py's conversions. No control step uses it; SET_PARAMS and
// power_on do. The operations work in place on references and are never
// inlined: on the AVR, 64-bit code and 10-byte structs by value cost flash.
//
// Hardware-free, no heap, no float; tests/test_firmware_drive.py checks every
// operation against CPython on random operands.
#ifndef ALEX_SOFT_DOUBLE_H
#define ALEX_SOFT_DOUBLE_H
#include <stdint.h>

// Configuration-time code: one copy each, never inlined (flash, not speed).
#define ALEX_CONFIG_CODE static __attribute__((noinline))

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

// x.m (any 64 bits) * 2**x.e rounded to 53 bits, ties to even; sticky says that
// nonzero bits lie below m's last bit (they break a tie upwards).
ALEX_CONFIG_CODE void sd_normalize(SoftDouble &x, bool sticky) {
    if (x.m == 0) {
        x.e = 0;
        return;
    }
    while (x.m < SD_HIDDEN) {  // fewer bits than a double holds: exact (no sticky then)
        x.m <<= 1;
        --x.e;
    }
    bool round_bit = false;
    while (x.m >> SD_BITS) {
        sticky = sticky || round_bit;
        round_bit = x.m & 1;
        x.m >>= 1;
        ++x.e;
    }
    if (round_bit && (sticky || (x.m & 1))) {
        ++x.m;
        if (x.m >> SD_BITS) {
            x.m >>= 1;
            ++x.e;
        }
    }
}

ALEX_CONFIG_CODE void sd_set_u32(SoftDouble &x, uint32_t v) {
    x.m = v;
    x.e = 0;
    sd_normalize(x, false);
}

// From the bits of a positive normal double (drive_config.h holds CPython's
// constants so, e.g. math.pi).
ALEX_CONFIG_CODE void sd_set_bits(SoftDouble &x, uint64_t bits) {
    x.m = (bits & (SD_HIDDEN - 1)) | SD_HIDDEN;
    x.e = (int16_t)((int16_t)((bits >> 52) & 0x7FF) - 1075);
}

// The bits of a non-negative normal value (or of 0.0): what the host tests print.
static inline uint64_t sd_to_bits(const SoftDouble &x) {
    if (x.m == 0) return 0;
    return ((uint64_t)(uint16_t)(x.e + 1075) << 52) | (x.m & (SD_HIDDEN - 1));
}

// x * 2**n, exact (no overflow or underflow in the configuration's ranges).
static inline void sd_scale2(SoftDouble &x, int16_t n) {
    if (x.m) x.e = (int16_t)(x.e + n);
}

// a *= b: the 106-bit product by shift and add, then its top 64 bits rounded.
ALEX_CONFIG_CODE void sd_mul(SoftDouble &a, const SoftDouble &b) {
    if (a.m == 0 || b.m == 0) {
        a.m = 0;
        a.e = 0;
        return;
    }
    uint64_t high = 0, low = 0;
    for (uint64_t bit = SD_HIDDEN; bit; bit >>= 1) {
        high = (high << 1) | (low >> 63);
        low <<= 1;
        if (b.m & bit) {
            low += a.m;
            if (low < a.m) ++high;
        }
    }
    // product = high * 2**64 + low < 2**106: keep product >> 42, the rest only breaks ties.
    a.m = (high << 22) | (low >> 42);
    a.e = (int16_t)(a.e + b.e + 42);
    sd_normalize(a, (low & (((uint64_t)1 << 42) - 1)) != 0);
}

// a /= b (b != 0): floor(a.m * 2**63 / b.m), in [2**62, 2**64), by long
// division, then rounded with the remainder as sticky.
ALEX_CONFIG_CODE void sd_div(SoftDouble &a, const SoftDouble &b) {
    if (a.m == 0) return;
    uint64_t remainder = a.m, quotient = 0;
    for (uint8_t i = 0; i < 64; ++i) {
        quotient <<= 1;
        if (remainder >= b.m) {
            remainder -= b.m;
            quotient |= 1;
        }
        remainder <<= 1;
    }
    a.m = quotient;
    a.e = (int16_t)(a.e - b.e - 63);
    sd_normalize(a, remainder != 0);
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
    if (x.m == 0 || t.m == 0) return x.m == t.m ? 0 : (x.m ? 1 : -1);
    if (x.e != t.e) return x.e < t.e ? -1 : 1;
    if (x.m != t.m) return x.m < t.m ? -1 : 1;
    return 0;
}

// floor(x.m * 2**-shift + half), where half is 1/2 (round) or 0 (truncate),
// saturated at 2**31 - 1 (only ever compared with a limit then).
static inline int32_t sd_whole(uint64_t m, int16_t shift, bool add_half) {
    if (shift <= 0) return SD_INT_MAX;  // >= 2**52
    if (shift > 63) return 0;
    if (add_half) m += (uint64_t)1 << (shift - 1);
    m >>= shift;
    return m > (uint64_t)SD_INT_MAX ? SD_INT_MAX : (int32_t)m;
}

// Python's round(x) for a float: to nearest, ties to even.
ALEX_CONFIG_CODE int32_t sd_round_even(const SoftDouble &x) {
    if (x.m == 0) return 0;
    const int16_t shift = (int16_t)-x.e;
    int32_t whole = sd_whole(x.m, shift, true);
    // floor(x + 1/2) rounds a tie up; to even instead when it landed odd.
    if (shift > 0 && shift < 64 && (whole & 1)
            && (x.m & (((uint64_t)1 << shift) - 1)) == (uint64_t)1 << (shift - 1))
        --whole;
    return whole;
}

// shared/fixed.py to_fixed(x, bits) for x >= 0: int(x * 2**bits + 0.5), with
// the double's rounding of the sum. Writing y = x * 2**bits (exact), that is
// floor(y + 0.5) for y >= 0.5 (the sum is exact, or rounds within the integer
// it lies in); below, the sum rounds up to 1.0 only for y = 0.5 - 2**-54, the
// one double in [0.25, 0.5) with a 53-bit mantissa of all ones.
ALEX_CONFIG_CODE int32_t sd_to_fixed(const SoftDouble &x, int16_t bits) {
    if (x.m == 0) return 0;
    const int16_t shift = (int16_t)(-x.e - bits);
    if (shift == 54) return x.m == (((uint64_t)1 << 53) - 1) ? 1 : 0;
    return shift > 54 ? 0 : sd_whole(x.m, shift, true);
}

// shared/fixed.py mantissa_shift(x, mantissa_bits, max_shift) for x >= 0: the
// largest shift <= max_shift with to_fixed(x, shift) < 2**mantissa_bits, and
// that mantissa; false where mantissa_shift raises (no shift fits).
ALEX_CONFIG_CODE bool sd_mantissa_shift(const SoftDouble &x, uint8_t mantissa_bits,
                                        uint8_t max_shift, int32_t &mantissa, uint8_t &shift) {
    const int32_t limit = (int32_t)1 << mantissa_bits;
    uint8_t s = 0;
    if (x.m)
        while (s < max_shift && sd_to_fixed(x, (int16_t)(s + 1)) < limit) ++s;
    const int32_t m = sd_to_fixed(x, s);
    if (m >= limit) return false;
    mantissa = m;
    shift = s;
    return true;
}

}  // namespace alex_uno
#endif
