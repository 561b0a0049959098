// Integer helpers of the Uno's control path (shared/fixed.py's rounding and
// saturation), each as cheap as the ATmega328P allows: constant shifts split
// into byte moves, inline 16 x 16 -> 32 multiplies. Hardware-free: it builds
// with avr-g++ and with the host g++.
#ifndef ALEX_FIXED_UNO_H
#define ALEX_FIXED_UNO_H
#include <stdint.h>
#include "drive_fixed.h"
#include "pid_uno_formats.h"

#define ALEX_INLINE static inline __attribute__((always_inline))
// The control step's functions, one copy each, compiled for speed whatever the
// build's flags (the sketch is built -Os, where the fuzzy-PID update misses
// issue 8's cycle budget); the ALEX_INLINE helpers they call are compiled with
// them. Measured: docs/benchmarks.md, "The Uno's fuzzy-PID path".
// ALEX_HOT_AT_BUILD_LEVEL (make ALEX_FLAGS=-DALEX_HOT_AT_BUILD_LEVEL) leaves
// them at the build's level: only to measure the sketch's size floor
// (docs/benchmarks.md), where the cycle musts fail.
#ifdef ALEX_HOT_AT_BUILD_LEVEL
#define ALEX_HOT static __attribute__((noinline))
#else
#define ALEX_HOT \
    static __attribute__((noinline, optimize("O3", "no-tree-pre", "no-reorder-blocks")))
#endif
// Configuration-time functions: small rather than fast, one copy.
#define ALEX_CONFIG_TIME static __attribute__((noinline, unused, optimize("Os")))
// Hides a loop's counter from the optimiser, which at -Os still lays a short
// loop out once per value when the values fold constants (configuration code).
#ifdef __AVR__
#define ALEX_OPAQUE(x) __asm__("" : "+r"(x))
#else
#define ALEX_OPAQUE(x) (void)0
#endif

namespace alex_uno {

static const int32_t TERM_ONE = (int32_t)1 << TERM_FRACTION_BITS;   // 1 PWM in the terms' Q16

// t >> shift for a constant shift. avr-gcc 5.4 turns a 32-bit shift by any count
// but 8, 16 and 24 into a bit-by-bit loop (~7 cycles a bit; 14 bits cost ~100),
// so on the AVR it is split into byte moves and at most 3 single-bit shifts;
// the empty asm statements keep the compiler from merging the parts again.
ALEX_INLINE uint32_t lsr_const(uint32_t t, uint8_t shift) {
#ifdef __AVR__
    if (shift >= 16) { t >>= 16; __asm__("" : "+r"(t)); shift -= 16; }
    if (shift >= 8) {
        t >>= 8; __asm__("" : "+r"(t)); shift -= 8;
        if (shift >= 5) {
            // 8 bits of headroom now: up by 8 - shift, then one byte down
            t <<= (8 - shift); __asm__("" : "+r"(t));
            t >>= 8;
            return t;
        }
        if (shift == 4) {
            // t < 2**24 now: its 3 bytes down by a nibble with swaps (12
            // cycles; the retune's >> 12), not a loop of 4 over 4 bytes (~30)
            uint8_t spill;
            __asm__(
                "swap %A[t]"         "\n\t"
                "andi %A[t], 0x0F"   "\n\t"
                "swap %B[t]"         "\n\t"
                "mov %[s], %B[t]"    "\n\t"
                "andi %[s], 0xF0"    "\n\t"
                "or %A[t], %[s]"     "\n\t"
                "andi %B[t], 0x0F"   "\n\t"
                "swap %C[t]"         "\n\t"
                "mov %[s], %C[t]"    "\n\t"
                "andi %[s], 0xF0"    "\n\t"
                "or %B[t], %[s]"     "\n\t"
                "andi %C[t], 0x0F"
                : [t] "+d"(t), [s] "=&d"(spill));
            return t;
        }
    }
    return t >> shift;
#else
    return t >> shift;
#endif
}

// value / 2**shift, half away from zero (shift >= 1); no '>>' of a negative value.
ALEX_INLINE int32_t shr_round(int32_t value, uint8_t shift) {
    const uint32_t half = (uint32_t)1 << (shift - 1);
    if (value < 0) return -(int32_t)lsr_const(half - (uint32_t)value, shift);
    return (int32_t)lsr_const((uint32_t)value + half, shift);
}

// shr_round(value, 16) for |value| < 2**31 - 2**15: (value + 2**15 - (value < 0))
// >> 16 is half away from zero; on the AVR the sum's high word, no negation.
ALEX_INLINE int16_t round_high_word(int32_t value) {
#ifdef __AVR__
    uint8_t sign;
    __asm__(
        "mov %[s], %D[v]"         "\n\t"
        "lsl %[s]"                "\n\t"   // C = value < 0
        "sbc %A[v], __zero_reg__" "\n\t"
        "sbc %B[v], __zero_reg__" "\n\t"
        "sbc %C[v], __zero_reg__" "\n\t"
        "sbc %D[v], __zero_reg__" "\n\t"
        "subi %B[v], 0x80"        "\n\t"   // + 2**15
        "sbci %C[v], 0xFF"        "\n\t"
        "sbci %D[v], 0xFF"
        : [v] "+d"(value), [s] "=&r"(sign));
    return (int16_t)((uint32_t)value >> 16);
#else
    return (int16_t)shr_round(value, 16);
#endif
}

// 16 x 16 -> 32-bit products. On the AVR these are inline MUL sequences
// (Atmel's AVR201 method) rather than calls to libgcc's __mulhisi3 and
// __umulhisi3, which cost a call, a return and register moves each time.
ALEX_INLINE int32_t mul16s(int16_t a, int16_t b) {
#ifdef __AVR__
    int32_t r;
    uint8_t zero;
    __asm__(
        "clr %[z]"            "\n\t"
        "muls %B[a], %B[b]"   "\n\t"
        "movw %C[r], r0"      "\n\t"
        "mul %A[a], %A[b]"    "\n\t"
        "movw %A[r], r0"      "\n\t"
        "mulsu %B[a], %A[b]"  "\n\t"
        "sbc %D[r], %[z]"     "\n\t"
        "add %B[r], r0"       "\n\t"
        "adc %C[r], r1"       "\n\t"
        "adc %D[r], %[z]"     "\n\t"
        "mulsu %B[b], %A[a]"  "\n\t"
        "sbc %D[r], %[z]"     "\n\t"
        "add %B[r], r0"       "\n\t"
        "adc %C[r], r1"       "\n\t"
        "adc %D[r], %[z]"     "\n\t"
        "clr __zero_reg__"
        : [r] "=&r"(r), [z] "=&r"(zero)
        : [a] "a"(a), [b] "a"(b));
    return r;
#else
    return (int32_t)a * b;
#endif
}

ALEX_INLINE uint32_t mul16u(uint16_t a, uint16_t b) {
#ifdef __AVR__
    uint32_t r;
    uint8_t zero;
    __asm__(
        "clr %[z]"            "\n\t"
        "mul %B[a], %B[b]"    "\n\t"
        "movw %C[r], r0"      "\n\t"
        "mul %A[a], %A[b]"    "\n\t"
        "movw %A[r], r0"      "\n\t"
        "mul %B[a], %A[b]"    "\n\t"
        "add %B[r], r0"       "\n\t"
        "adc %C[r], r1"       "\n\t"
        "adc %D[r], %[z]"     "\n\t"
        "mul %B[b], %A[a]"    "\n\t"
        "add %B[r], r0"       "\n\t"
        "adc %C[r], r1"       "\n\t"
        "adc %D[r], %[z]"     "\n\t"
        "clr __zero_reg__"
        : [r] "=&r"(r), [z] "=&r"(zero)
        : [a] "r"(a), [b] "r"(b));
    return r;
#else
    return (uint32_t)a * b;
#endif
}

// (a * b + 2**15) >> 16 for a < 2**7, so that the result is < 2**8: two MULs.
// The product's low byte cannot carry, and the rounding's carry out of the
// second byte is that byte's bit 7.
ALEX_INLINE uint8_t mul7x16u_high_round(uint8_t a, uint16_t b) {
#ifdef __AVR__
    uint8_t result, middle;
    __asm__(
        "mul %[a], %A[b]"     "\n\t"
        "mov %[m], r1"        "\n\t"
        "mul %[a], %B[b]"     "\n\t"
        "mov %[r], r1"        "\n\t"
        "add %[m], r0"        "\n\t"
        "clr __zero_reg__"    "\n\t"
        "adc %[r], __zero_reg__" "\n\t"
        "lsl %[m]"            "\n\t"
        "adc %[r], __zero_reg__"
        : [r] "=&r"(result), [m] "=&r"(middle)
        : [a] "r"(a), [b] "r"(b));
    return result;
#else
    return (uint8_t)(((uint32_t)a * b + 32768u) >> 16);
#endif
}

ALEX_INLINE int32_t sat32(int32_t v, int32_t lo, int32_t hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

ALEX_INLINE int16_t sat16(int32_t v, int16_t lo, int16_t hi) {
    return (int16_t)(v < lo ? lo : (v > hi ? hi : v));
}

// sat16 for configuration time: one copy, called.
ALEX_CONFIG_TIME int16_t sat16_small(int32_t v, int16_t lo, int16_t hi) {
    return sat16(v, lo, hi);
}

// sat32(v, -INPUT_LIMIT, INPUT_LIMIT) with a one-byte test for the usual case:
// |v| < 2**29 - 2**24 when the top byte, offset by 0x1F, is below 0x3E.
ALEX_INLINE int32_t sat_input(int32_t v) {
    if ((uint8_t)((uint8_t)((uint32_t)v >> 24) + 0x1Fu) < 0x3Eu) return v;
    return sat32(v, -INPUT_LIMIT, INPUT_LIMIT);
}

// sat16(v, -ERROR_LIMIT, ERROR_LIMIT) as one unsigned comparison for the usual case.
ALEX_INLINE int16_t sat_error(int32_t v) {
    if ((uint32_t)(v + ERROR_LIMIT) <= (uint32_t)(2 * ERROR_LIMIT)) return (int16_t)v;
    return v < 0 ? (int16_t)-ERROR_LIMIT : ERROR_LIMIT;
}

// shr_round for configuration time: any shift (>= 1), small; a whole byte
// first, so that a variable shift loops at most 7 times.
ALEX_CONFIG_TIME uint32_t lsr_small(uint32_t t, uint8_t shift) {
    if (shift >= 8) { t >>= 8; shift = (uint8_t)(shift - 8); }
    if (shift >= 8) { t >>= 8; shift = (uint8_t)(shift - 8); }
    return t >> shift;
}
ALEX_CONFIG_TIME int32_t shr_round_small(int32_t value, uint8_t shift) {
    const uint32_t half = (uint32_t)1 << (shift - 1);
    if (value < 0) return -(int32_t)lsr_small(half - (uint32_t)value, shift);
    return (int32_t)lsr_small((uint32_t)value + half, shift);
}

// mantissa * signal / 2**shift in Q16, saturated; a negative shift is a left
// shift with a pre-limit (shared.pid_uno.scaled_term_q16).
ALEX_INLINE int32_t scaled_term_q16(int16_t mantissa, int16_t signal, int8_t shift) {
    const int32_t product = mul16s(mantissa, signal);
    if (shift > 0) {
        // |product| <= 32767 * 16383 < 2**29 = 2 * (TERM_LIMIT_Q16 + 1): after a
        // right shift of 2 or more it is within the limit already.
        const int32_t value = shr_round(product, (uint8_t)shift);
        return shift >= 2 ? value : sat32(value, -TERM_LIMIT_Q16, TERM_LIMIT_Q16);
    }
    if (shift == 0) {
        // the usual case first: |product| < 2**28 - 2**16, a test of the high word
        if ((uint16_t)((uint16_t)((uint32_t)product >> 16) + 4095u) <= 8190u) return product;
        return sat32(product, -TERM_LIMIT_Q16, TERM_LIMIT_Q16);
    }
    // a left shift, pre-limited so that it cannot overflow (shared/ saturates
    // after it too, to the same effect)
    const uint8_t left = (uint8_t)(-shift);
    const int32_t pre_limit = TERM_LIMIT_Q16 >> left;
    const int16_t high_limit = (int16_t)((pre_limit >> 16) - 1);
    const int16_t high = (int16_t)((uint32_t)product >> 16);
    if (high >= -high_limit && high <= high_limit) return product * ((int32_t)1 << left);
    return sat32(product, -pre_limit, pre_limit) * ((int32_t)1 << left);
}

// scaled_term_q16 for configuration time (the same integers): small rather than fast.
ALEX_CONFIG_TIME int32_t scaled_term_q16_small(int16_t mantissa, int16_t signal, int8_t shift) {
    const int32_t product = (int32_t)mantissa * signal;
    if (shift > 0)
        return sat32(shr_round_small(product, (uint8_t)shift), -TERM_LIMIT_Q16, TERM_LIMIT_Q16);
    if (shift == 0) return sat32(product, -TERM_LIMIT_Q16, TERM_LIMIT_Q16);
    const uint8_t left = (uint8_t)(-shift);
    const int32_t pre_limit = TERM_LIMIT_Q16 >> left;
    return sat32(product, -pre_limit, pre_limit) * ((int32_t)1 << left);
}

}  // namespace alex_uno
#endif
