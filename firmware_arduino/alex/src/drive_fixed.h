// The integer helpers of shared/fixed.py that the drive brain uses, shaped for
// the ATmega328P: it has an 8 x 8 multiplier, and avr-gcc 5.4 turns a 32-bit
// shift by a count other than 8, 16 or 24 into a loop of ~7 cycles a bit and a
// 32 x 32 multiply into a libgcc call. So shifts move whole bytes first, then
// at most 7 single bits, and products whose factors are known to fit int16
// take the 16 x 16 path (the same integer). Half away from zero, never '>>' of a negative value,
// explicit saturation; shifts may be run-time values (fuzzy_pid_uno.h has its
// own, for compile-time shifts only). A range check to pick the 16 x 16 path at
// run time costs more than it saves, so mul16 is for factors known to fit.
#ifndef ALEX_DRIVE_FIXED_H
#define ALEX_DRIVE_FIXED_H
#include <stdint.h>

// Configuration-time code: one copy each, never inlined (flash, not speed);
// unused in some programs, which is no warning.
#define ALEX_CONFIG_CODE static __attribute__((noinline, unused))

namespace alex_uno {

// The tag of a constructor that leaves the object's fields as they are: for a
// part whose owner zeroes its memory in one byte loop and sets what is not 0
// (DriveBrain's blank constructor), instead of a store per field.
enum Blank { BLANK };

// Keeps avr-gcc from merging the byte moves and bit shifts back into one loop.
#ifdef __AVR__
#define ALEX_KEEP(t) __asm__("" : "+r"(t))
#else
#define ALEX_KEEP(t) (void)0
#endif

// int16's range as int32 (on the AVR an int is 16 bits, so the literal
// -0x8000 would be the unsigned 0x8000).
static const int32_t INT16_LOW = -32767 - 1;
static const int32_t INT16_HIGH = 32767;

static inline int32_t clamp32(int32_t value, int32_t low, int32_t high) {
    return value < low ? low : (value > high ? high : value);
}

// t >> s and t << s for s < 32.
static inline uint32_t shift_right_u32(uint32_t t, uint8_t s) {
    if (s & 16) { t >>= 16; ALEX_KEEP(t); }
    if (s & 8) { t >>= 8; ALEX_KEEP(t); }
    for (uint8_t b = s & 7; b; --b) { t >>= 1; ALEX_KEEP(t); }
    return t;
}

static inline uint32_t shift_left_u32(uint32_t t, uint8_t s) {
    if (s & 16) { t <<= 16; ALEX_KEEP(t); }
    if (s & 8) { t <<= 8; ALEX_KEEP(t); }
    for (uint8_t b = s & 7; b; --b) { t <<= 1; ALEX_KEEP(t); }
    return t;
}

// fixed.py shr_round: value / 2**shift, half away from zero (shift >= 1), on
// the magnitude, with one shift: (m + 2**(shift-1)) >> shift is
// ((m >> (shift-1)) + 1) >> 1, and needs no 2**(shift-1) (a second run-time
// shift) nor room above m.
static inline int32_t round_shift(int32_t value, uint8_t shift) {
    const bool negative = value < 0;
    uint32_t m = negative ? 0u - (uint32_t)value : (uint32_t)value;
    m = (shift_right_u32(m, (uint8_t)(shift - 1)) + 1u) >> 1;
    return negative ? -(int32_t)m : (int32_t)m;
}

// The same for a shift known at compile time, inlined so that the shift is
// byte moves and a few single bits (the control tick's Q10 references).
template <uint8_t SHIFT>
__attribute__((always_inline)) static inline int32_t round_shift_by(int32_t value) {
    static_assert(SHIFT >= 1 && SHIFT < 32, "round_shift_by: 1 <= SHIFT < 32");
    const bool negative = value < 0;
    uint32_t m = negative ? 0u - (uint32_t)value : (uint32_t)value;
    m = (shift_right_u32(m, (uint8_t)(SHIFT - 1)) + 1u) >> 1;
    return negative ? -(int32_t)m : (int32_t)m;
}

// a * b for a in int16 (the caller knows): the 16 x 16 -> 32 path.
static inline int32_t mul16(int32_t a, int16_t b) { return (int32_t)(int16_t)a * b; }

// fixed.py mul_shift: value * mantissa / 2**shift, rounded (the product within +-2**30).
static inline int32_t scale_by(int32_t value, int16_t mantissa, uint8_t shift) {
    const int32_t product = value * mantissa;
    return shift ? round_shift(product, shift) : product;
}

// Wrap-safe time and counter arithmetic: a - b as the int32 it is when the
// two are within 2**31 of each other (shared/ has unbounded ints).
static inline int32_t wrap_diff(uint32_t a, uint32_t b) { return (int32_t)(a - b); }
static inline int32_t wrap_diff(int32_t a, int32_t b) { return (int32_t)((uint32_t)a - (uint32_t)b); }

}  // namespace alex_uno
#endif
