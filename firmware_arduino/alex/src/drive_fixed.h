// The integer helpers of shared/fixed.py that the drive brain uses with a
// run-time shift (fuzzy_pid_uno.h has its own, for constant shifts only).
// Half away from zero, never '>>' of a negative value, explicit saturation.
#ifndef ALEX_DRIVE_FIXED_H
#define ALEX_DRIVE_FIXED_H
#include <stdint.h>

namespace alex_uno {

static inline int32_t clamp32(int32_t value, int32_t low, int32_t high) {
    return value < low ? low : (value > high ? high : value);
}

// fixed.py shr_round: value / 2**shift, half away from zero (shift >= 1).
static inline int32_t round_shift(int32_t value, uint8_t shift) {
    const uint32_t half = (uint32_t)1 << (shift - 1);
    if (value < 0) return -(int32_t)((half - (uint32_t)value) >> shift);
    return (int32_t)(((uint32_t)value + half) >> shift);
}

// fixed.py mul_shift: value * mantissa / 2**shift, rounded (the product within +-2**30).
static inline int32_t scale_by(int32_t value, int32_t mantissa, uint8_t shift) {
    const int32_t product = value * mantissa;
    return shift ? round_shift(product, shift) : product;
}

// Wrap-safe time and counter arithmetic: a - b as the int32 it is when the
// two are within 2**31 of each other (shared/ has unbounded ints).
static inline int32_t wrap_diff(uint32_t a, uint32_t b) { return (int32_t)(a - b); }
static inline int32_t wrap_diff(int32_t a, int32_t b) { return (int32_t)((uint32_t)a - (uint32_t)b); }

}  // namespace alex_uno
#endif
