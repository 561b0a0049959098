// The Uno's fuzzy self-tuning PID: a C++ port, operation for operation, of
// shared/fuzzy/uniform.py (closed-form centroid) and shared/fuzzy_pid_uno.py
// (FuzzyPIDUno) over pid_uno.h (shared/pid_uno.py). Hardware-free: it builds
// with avr-g++ and with the host g++. No division and no variable shift in a
// step: every shift is a compile-time constant (fuzzy_pid_uno_tables.h and
// pid_uno_formats.h, generated from shared/), and SET_GAINS changes only the
// run-time mantissas (fuzzy_pid_configure_q16).
// Formats and the error bound: docs/fuzzy.md, "The Uno's integer path".
#ifndef ALEX_FUZZY_PID_UNO_H
#define ALEX_FUZZY_PID_UNO_H
#include <stdint.h>
#include "fixed_uno.h"
#include "pid_uno.h"
#include "fuzzy_pid_uno_tables.h"

#define END_OF_PLAN 0x01u

namespace alex_uno {

// round(x * y / 4096) for x, y <= 4096, as (4x * 4y + 2**15) >> 16: the same
// integer, and on the AVR the shift by 16 is a move of the high word.
ALEX_INLINE uint16_t mul_q12(uint16_t x, uint16_t y) {
    return (uint16_t)((mul16u((uint16_t)(x << 2), (uint16_t)(y << 2)) + 32768u) >> 16);
}

// mul_q12(w, w) for w <= 4096: x = 4w <= 2**14, and (x^2 + 2**15) >> 16 from
// three MULs (the cross product once, doubled: 2 xh xl < 2**16). The square's
// low byte cannot carry; the rounding's carry out of its second byte is that
// byte's bit 7.
ALEX_INLINE uint16_t square_q12(uint16_t w) {
#ifdef __AVR__
    const uint16_t x = (uint16_t)(w << 2);
    uint16_t result;
    uint8_t middle;
    __asm__(
        "mul %A[x], %A[x]"        "\n\t"
        "mov %[m], r1"            "\n\t"
        "mul %B[x], %B[x]"        "\n\t"
        "movw %A[r], r0"          "\n\t"
        "mul %B[x], %A[x]"        "\n\t"
        "lsl r0"                  "\n\t"
        "rol r1"                  "\n\t"
        "add %[m], r0"            "\n\t"
        "adc %A[r], r1"           "\n\t"
        "clr __zero_reg__"        "\n\t"
        "adc %B[r], __zero_reg__" "\n\t"
        "lsl %[m]"                "\n\t"
        "adc %A[r], __zero_reg__" "\n\t"
        "adc %B[r], __zero_reg__"
        : [r] "=&r"(result), [m] "=&r"(middle)
        : [x] "r"(x));
    return result;
#else
    return mul_q12(w, w);
#endif
}

// shr_round(moment, shift) for a shift of 1 to 3 and |moment| < 2**18, the
// quotient within int16: (moment + 2**(shift-1) - (moment < 0)) >> shift is
// half away from zero; on the AVR on the low 3 bytes, an arithmetic shift
// unrolled, no negation.
ALEX_INLINE int16_t moment_shift(int32_t moment, const uint8_t shift) {
#ifdef __AVR__
    uint8_t sign;
    __asm__(
        "mov %[s], %D[t]"          "\n\t"
        "lsl %[s]"                 "\n\t"   // C = moment < 0
        "sbc %A[t], __zero_reg__"  "\n\t"
        "sbc %B[t], __zero_reg__"  "\n\t"
        "sbc %C[t], __zero_reg__"  "\n\t"
        "subi %A[t], %[minus_half]" "\n\t"  // + 2**(shift-1)
        "sbci %B[t], 0xFF"         "\n\t"
        "sbci %C[t], 0xFF"         "\n\t"
        ".rept %[n]"               "\n\t"
        "asr %C[t]"                "\n\t"
        "ror %B[t]"                "\n\t"
        "ror %A[t]"                "\n\t"
        ".endr"
        : [t] "+d"(moment), [s] "=&r"(sign)
        : [minus_half] "i"((uint8_t)(256 - (1 << (shift - 1)))), [n] "i"(shift));
    return (int16_t)(uint16_t)moment;
#else
    return (int16_t)shr_round(moment, shift);
#endif
}

// 2048 * moment / area by the reciprocal table (area in [3072, 26624]): the
// area is scaled by f in {1, 2, 4, 8} into [2**14, 2**15), and m3 =
// round(f * moment / 8), as shared/ computes it, is taken in one step.
ALEX_INLINE int16_t divide(int32_t moment, uint16_t area) {
    int16_t m3;
    if (area < 8192u) {
        area <<= 2;
        if (area < 16384u) {
            area <<= 1;
            m3 = (int16_t)moment;                     // |moment| < 6 * 4096 here
        } else {
            m3 = moment_shift(moment, 1);
        }
    } else if (area < 16384u) {
        area <<= 1;
        m3 = moment_shift(moment, 2);
    } else {
        m3 = moment_shift(moment, 3);
    }
    const uint8_t index = (uint8_t)((uint8_t)(area >> 8) - 64u);
    const uint8_t fraction = (uint8_t)area;
    const uint16_t upper = ALEX_READ_WORD(&RECIP_Q28[index]);
    const uint8_t step = (uint8_t)(upper - ALEX_READ_WORD(&RECIP_Q28[index + 1]));  // <= 252
    const uint16_t reciprocal = upper - (uint16_t)(((uint16_t)step * fraction + 128u) >> 8);
    // shr_round(product, 14), |product| <= 2**29: (product + 2**13 - (product < 0))
    // >> 14 is half away from zero, taken as the high word of that sum times 4
    // (an arithmetic shift without a loop, and no negation).
    int32_t t = mul16s(m3, (int16_t)reciprocal);
#ifdef __AVR__
    uint8_t sign;
    __asm__(
        "mov %[s], %D[t]"        "\n\t"
        "lsl %[s]"               "\n\t"   // C = product < 0
        "sbc %A[t], __zero_reg__" "\n\t"
        "sbc %B[t], __zero_reg__" "\n\t"
        "sbc %C[t], __zero_reg__" "\n\t"
        "sbc %D[t], __zero_reg__" "\n\t"
        "subi %B[t], 0xE0"       "\n\t"   // + 2**13
        "sbci %C[t], 0xFF"       "\n\t"
        "sbci %D[t], 0xFF"       "\n\t"
        "lsl %A[t]"              "\n\t"
        "rol %B[t]"              "\n\t"
        "rol %C[t]"              "\n\t"
        "rol %D[t]"              "\n\t"
        "lsl %A[t]"              "\n\t"
        "rol %B[t]"              "\n\t"
        "rol %C[t]"              "\n\t"
        "rol %D[t]"
        : [t] "+d"(t), [s] "=&r"(sign));
    return (int16_t)((uint32_t)t >> 16);
#else
    return (int16_t)shr_round(t, 14);
#endif
}

// The 3 values the cell's 4 rule strengths take (X, lo_a, lo_b) and the terms
// they share across outputs, 8 bytes a value, so that a plan entry's bits 3-4
// (v << 3) are the byte offset of its value and bits 1-2 times 4 that of its
// overlap's value.
struct RuleTerms {
    uint16_t s;           // strength, Q12
    uint16_t square;      // round(s^2 / 4096)
    uint16_t half;        // an end set's half triangle, 2s - s^2 (Q13); a whole one is twice it
    uint16_t overlap;     // 2c - 2 c^2, c = min(s, 1/2), Q13
};
struct CellTerms {
    RuleTerms rule[3];
};

ALEX_INLINE const RuleTerms &rule_at(const CellTerms &t, uint8_t byte_offset) {
    return *(const RuleTerms *)((const uint8_t *)t.rule + byte_offset);
}

ALEX_INLINE uint8_t set_of(uint8_t entry) {
#ifdef __AVR__
    // entry >> 5 as swap, shift, mask: 3 cycles (from C, avr-gcc widens the
    // shift to 16 bits)
    __asm__("swap %0" "\n\t" "lsr %0" "\n\t" "andi %0, 7" : "+d"(entry));
    return entry;
#else
    return (uint8_t)(entry >> 5);
#endif
}

// An end set's tip: its moment about its own peak, w/2 - w^2/2 + w^3/6, times 2
// half-steps. Not inlined: the centroid's entries are laid out 4 times over, and
// an update meets an end set less than once on average (the golden vectors: 0.85).
ALEX_HOT int16_t end_tip(const RuleTerms &q) {
    const uint16_t w = q.s;
    const uint16_t square = q.square;
    const uint16_t cube = mul_q12(square, w);
    const int16_t third = (int16_t)((mul16u(cube, 21846u) + 32768u) >> 16);
    return (int16_t)(2 * ((int16_t)w - (int16_t)square + third));
}

// One output: the plan's entries (set k, the rule giving its strength, the rule
// giving its overlap with the entry before), then the closed form. A set whose
// rule has strength 0 adds 0 to every sum, as shared/ skips it.
// The moment about the centre in half-steps is sum (2k - last) * part minus
// sum (2k - 1 - last) * overlap = 2 K - last * area + sum overlap (+ the end
// sets' tips), with K = sum k * (part - overlap): one 16-bit multiply an entry,
// since 0 <= part - overlap <= 8192 and k <= 7.
// The plan's sets count from the cell's lowest one: low5 (lowest << 5) added to
// an entry gives its set.
ALEX_INLINE int16_t centroid(const uint8_t *plan, uint8_t low5, const CellTerms &t) {
    const uint8_t last = N_OUT_SETS - 1;
    uint16_t area = 0;
    uint16_t overlaps = 0;
    int16_t tips = 0;
    uint32_t k_sum = 0;
    for (uint8_t e = 0; e < 4; ++e) {
        uint8_t entry = ALEX_READ_BYTE(plan + e);
        if (entry == END_OF_PLAN) break;
        entry = (uint8_t)(entry + low5);
        const uint8_t k = set_of(entry);
        const RuleTerms &q = rule_at(t, entry & 0x18u);
        uint16_t part = q.half;
        if (k == 0 || k == last) {
            const int16_t tip = end_tip(q);
            tips += k == 0 ? tip : (int16_t)-tip;
        } else {
            part <<= 1;
        }
        if (entry & 1u) {
            const uint16_t overlap = rule_at(t, (uint8_t)((entry & 6u) << 2)).overlap;
            overlaps += overlap;
            part -= overlap;
        }
        area += part;
        k_sum += (uint16_t)(k * part);
    }
    const int32_t moment = 2 * (int32_t)k_sum - (int32_t)last * area + overlaps + tips;
    return divide(moment, area);
}

// The closed-form centroids of all outputs at positions ye, yec (Q12 steps,
// already within [0, (N - 1) * 4096]).
ALEX_HOT void offsets_from_positions(int16_t ye, int16_t yec, int16_t *offsets) {
    uint8_t i = (uint8_t)(ye >> 12);
    uint16_t a = (uint16_t)ye & 4095u;
    if (i == N_E - 1) { i -= 1; a = 4096u; }
    uint8_t m = (uint8_t)(yec >> 12);
    uint16_t b = (uint16_t)yec & 4095u;
    if (m == N_EC - 1) { m -= 1; b = 4096u; }
    CellTerms t;
    const uint16_t lo_a = a < 2048u ? a : (uint16_t)(4096u - a);
    const uint16_t lo_b = b < 2048u ? b : (uint16_t)(4096u - b);
    {
        // X = min(1 - lo_a, 1 - lo_b) >= 1/2: its overlap term is the constant 2048
        RuleTerms &q = t.rule[0];
        const uint16_t w = (uint16_t)(4096u - (lo_a > lo_b ? lo_a : lo_b));
        const uint16_t sq = square_q12(w);
        q.s = w;
        q.square = sq;
        q.half = (uint16_t)(2 * w - sq);
        q.overlap = 2048u;
    }
    for (uint8_t v = 1; v < 3; ++v) {
        // lo_a, lo_b <= 1/2: the overlap term is 2w - 2w^2
        RuleTerms &q = t.rule[v];
        const uint16_t w = v == 1 ? lo_a : lo_b;
        const uint16_t sq = square_q12(w);
        q.s = w;
        q.square = sq;
        q.half = (uint16_t)(2 * w - sq);
        q.overlap = (uint16_t)(2 * w - 2 * sq);
    }
    // which of the cell's 8 triangles: there the order of the strengths is fixed
    const uint8_t below = a < b;
    const uint8_t left = a + b < 4096u;
    const uint8_t third = below == left ? (uint8_t)(b < 2048u) : (uint8_t)(a < 2048u);
    const uint8_t triangle4 = (uint8_t)(((below << 2) | (left << 1) | third) << 2);
    const uint8_t *codes = CELL_PLANS[i * (N_EC - 1) + m];
    // One copy of the centroid for the 3 outputs: the empty asm hides the
    // count from the optimiser, which would otherwise lay the centroid out
    // three times over (measured: 3.8 KB more flash for ~20 cycles less).
    uint8_t outputs = N_OUTPUTS;
#ifdef __AVR__
    __asm__("" : "+r"(outputs));
#endif
    for (uint8_t o = 0; o < outputs; ++o) {
        // the cell's code for output o: its pattern's plans (32 bytes each) and lowest set
        const uint8_t code = ALEX_READ_BYTE(codes + o);
        const uint8_t *plan = &PATTERN_PLANS[0][0][0] + ((uint16_t)(code & 0xF8u) << 2) + triangle4;
        offsets[o] = centroid(plan, (uint8_t)(code << 5), t);
    }
}

// The same for any positions, clamped first (UniformCentroid.evaluate_q12).
static inline void fuzzy_offsets(int32_t ye, int32_t yec, int16_t *offsets) {
    ye = sat32(ye, 0, (N_E - 1) * 4096);
    yec = sat32(yec, 0, (N_EC - 1) * 4096);
    offsets_from_positions((int16_t)ye, (int16_t)yec, offsets);
}

struct FuzzyPidUno {
    PidUno pid;
    int16_t base[3];        // the operator's base gains, mantissas (KP_FRACTION_BITS, ...)
    int16_t min[3], max[3]; // where the tuner may take each gain
    int16_t slope[3];       // each gain's scale, in the gain's own format
    int16_t input_m[2];     // ke, kec as whole Q12 steps per tick (INPUT_FRACTION_BITS = 0)
    int16_t input_limit[2]; // beyond this |error| (|change|) the position is clipped anyway
    int16_t offsets[3];     // dKp, dKi, dKd: Q12 of h from each range's midpoint
    int16_t last_error;
    uint8_t started, fuzzy;
};

ALEX_INLINE int16_t input_position(int16_t value, int16_t limit, int16_t mantissa,
                                   int16_t zero_q12, int16_t top_q16) {
    value = value < -limit ? (int16_t)-limit : (value > limit ? limit : value);
    const int32_t y = zero_q12 + mul16s(value, mantissa);   // INPUT_FRACTION_BITS = 0
    return (int16_t)(y < 0 ? 0 : (y > top_q16 ? top_q16 : y));
}

// Which output tunes gain g (0 kp, 1 ki, 2 kd): g itself in the seed's order.
ALEX_INLINE uint8_t output_of_gain(uint8_t g) {
    if (OUT_KP == 0 && OUT_KI == 1 && OUT_KD == 2) return g;
    return g == 0 ? OUT_KP : (g == 1 ? OUT_KI : OUT_KD);
}

// The gains the next step runs with, tuned by the offsets (the fuzzy layer on).
ALEX_INLINE void fuzzy_pid_retune_step(FuzzyPidUno &s) {
    for (uint8_t g = 0; g < 3; ++g)
        s.pid.gains[g] = sat16(s.base[g] + shr_round(mul16s(s.offsets[output_of_gain(g)],
                                                            s.slope[g]), SLOPE_FRACTION_BITS),
                               s.min[g], s.max[g]);
}

// Configuration time from here to fuzzy_pid_set_auto: small rather than fast
// (one copy each, loops the optimiser may not unroll, libgcc's multiply and
// drive_fixed.h's round_shift instead of the step's inline forms; the same
// integers).

// Gain g tuned by the offsets, within [min, max] (fuzzy_pid_retune_step's).
ALEX_CONFIG_TIME int16_t tuned_gain(const FuzzyPidUno &s, uint8_t g) {
    const int32_t product = (int32_t)s.offsets[output_of_gain(g)] * s.slope[g];
    return sat16_small(s.base[g] + round_shift(product, SLOPE_FRACTION_BITS), s.min[g], s.max[g]);
}

// The same at configuration time, a loop: tuned by the offsets, or the base.
ALEX_CONFIG_TIME void fuzzy_pid_retune(FuzzyPidUno &s) {
    for (uint8_t g = 0; g < 3; ++g) {
        ALEX_OPAQUE(g);
        s.pid.gains[g] = s.fuzzy ? tuned_gain(s, g) : s.base[g];
    }
}

ALEX_CONFIG_TIME void fuzzy_pid_reset(FuzzyPidUno &s, int32_t measurement) {
    pid_uno_reset(s.pid, measurement);
    s.started = 0;
    s.last_error = 0;
    s.offsets[0] = s.offsets[1] = s.offsets[2] = 0;
    fuzzy_pid_retune(s);
}

// New base gains (clamped to [min, max]) from the next step on; bumpless folds
// the P and D change into the integral.
ALEX_CONFIG_TIME void fuzzy_pid_set_gain_array(FuzzyPidUno &s, const int16_t *k, bool bumpless) {
    for (uint8_t g = 0; g < 3; ++g) {
        ALEX_OPAQUE(g);
        s.base[g] = sat16_small(k[g], s.min[g], s.max[g]);
    }
    fuzzy_pid_retune(s);
    pid_uno_set_gain_array(s.pid, s.pid.gains, bumpless);
}

ALEX_CONFIG_TIME void fuzzy_pid_set_gain_mantissas(FuzzyPidUno &s, int16_t kp, int16_t ki,
                                                int16_t kd, bool bumpless) {
    const int16_t k[3] = {kp, ki, kd};
    fuzzy_pid_set_gain_array(s, k, bumpless);
}

// Gain g's (0 kp, 1 ki, 2 kd) format and range, without a table in RAM.
ALEX_INLINE uint8_t gain_bits(uint8_t g) {
    return g == 0 ? KP_FRACTION_BITS : (g == 1 ? KI_FRACTION_BITS : KD_FRACTION_BITS);
}
ALEX_INLINE int32_t gain_max_q16(uint8_t g) {
    return g == 0 ? GAIN_MAX_Q16_KP : (g == 1 ? GAIN_MAX_Q16_KI : GAIN_MAX_Q16_KD);
}

// mantissa_from_q16: a Q16.16 value at gain g's fraction bits. A shift by 8
// (kp's and kd's formats) is a byte move: a motion's start converts 4 such
// values a wheel, where round_shift would loop over 7 bits for its half.
ALEX_CONFIG_TIME int16_t q16_to_gain(int32_t value_q16, uint8_t g) {
    const uint8_t shift = (uint8_t)(16 - gain_bits(g));
    if (shift == 0) return (int16_t)value_q16;
    if (shift == 8) {
        // shr_round(value_q16, 8) on the magnitude, one shift
        const uint32_t t = value_q16 < 0 ? (uint32_t)0 - (uint32_t)value_q16 : (uint32_t)value_q16;
        const int16_t q = (int16_t)((t + 128u) >> 8);
        return value_q16 < 0 ? (int16_t)-q : q;
    }
    return (int16_t)round_shift(value_q16, shift);
}

ALEX_INLINE bool within(int32_t value, int32_t lowest, int32_t highest) {
    return value >= lowest && value <= highest;
}

// The wire's values (SET_GAINS: Q16.16 per control tick). Returns false, and
// changes nothing, for a value outside what the formats hold (SET_GAINS's
// field ranges already refuse those on the wire).
// The body, inlined into its one caller in the sketch (WheelControllers'
// configure: its arguments are not passed twice); fuzzy_pid_configure_q16
// below is the called form for everyone else.
ALEX_INLINE bool fuzzy_pid_configure_q16_body(FuzzyPidUno &s, const int32_t *gains_q16,
                                              int32_t ke_q16, int32_t kec_q16,
                                              const int32_t *scales_q16, bool fuzzy,
                                              bool bumpless) {
    for (uint8_t g = 0; g < 3; ++g) {
        ALEX_OPAQUE(g);
        const int32_t top = gain_max_q16(g);
        if (!within(gains_q16[g], 0, top) || !within(scales_q16[g], 0, top)) return false;
    }
    if (!within(ke_q16, INPUT_Q16_MIN, INPUT_Q16_MAX)) return false;
    if (!within(kec_q16, INPUT_Q16_MIN, INPUT_Q16_MAX)) return false;
    // Nothing can fail from here on.
    const int32_t k_q16[2] = {ke_q16, kec_q16};
    static_assert(ZERO_E_Q12 == ZERO_EC_Q12 && N_E == N_EC, "one reach for E and EC");
    // the mantissas are >= 1 (the least input rounds to 1) and reach + 1 < 2**16
    static_assert(INPUT_Q16_MIN >= (1 << (16 - 12 + INPUT_FRACTION_BITS - 1)), "mantissa >= 1");
    static_assert((N_E - 1) * 4096 < 65535, "reach + 1 fits 16 bits");
    const int16_t zero = ZERO_E_Q12;
    const int16_t top = (N_E - 1) * 4096;
    const int32_t reach = zero > top - zero ? zero : top - zero;
    for (uint8_t k = 0; k < 2; ++k) {
        ALEX_OPAQUE(k);
        const int16_t mantissa = (int16_t)round_shift(k_q16[k], 16 - 12 + INPUT_FRACTION_BITS);
        // a 16-bit division (both positive), at configuration only
        const int32_t limit = (int32_t)((uint16_t)(reach + 1) / (uint16_t)mantissa) + 1;
        s.input_m[k] = mantissa;
        s.input_limit[k] = (int16_t)(limit < ERROR_LIMIT ? limit : ERROR_LIMIT);
    }
    int16_t base[3];
    for (uint8_t g = 0; g < 3; ++g) {
        ALEX_OPAQUE(g);
        base[g] = q16_to_gain(gains_q16[g], g);
        const int16_t slope = q16_to_gain(scales_q16[g], g);
        const int32_t reach_g = (int32_t)REACH_STEPS * slope;
        s.slope[g] = slope;
        s.min[g] = sat16_small(base[g] - reach_g, 0, MANTISSA_LIMIT);
        s.max[g] = sat16_small(base[g] + reach_g, 0, MANTISSA_LIMIT);
    }
    s.fuzzy = fuzzy ? 1 : 0;
    fuzzy_pid_set_gain_array(s, base, bumpless);
    return true;
}

ALEX_CONFIG_TIME bool fuzzy_pid_configure_q16(FuzzyPidUno &s, const int32_t *gains_q16,
                                           int32_t ke_q16, int32_t kec_q16,
                                           const int32_t *scales_q16, bool fuzzy,
                                           bool bumpless) {
    return fuzzy_pid_configure_q16_body(s, gains_q16, ke_q16, kec_q16, scales_q16, fuzzy, bumpless);
}

// The controller before its first configuration: out on +-pwm_limit, every
// gain, range and offset 0, positions unscaled (fuzzy_pid_init's first half;
// its fuzzy_pid_reset then sets the PID's state as pid_uno_init would).
ALEX_CONFIG_TIME void fuzzy_pid_blank(FuzzyPidUno &s, int16_t pwm_limit) {
    // every field 0 but those set below (a byte loop: smaller than a store each)
    uint8_t *bytes = (uint8_t *)&s;
    for (uint8_t i = 0; i < sizeof s; ++i) bytes[i] = 0;
    pid_uno_limits(s.pid, (int16_t)-pwm_limit, pwm_limit);
    s.input_m[0] = s.input_m[1] = 1;
    s.input_limit[0] = s.input_limit[1] = ERROR_LIMIT;
    s.fuzzy = 1;
}

// Out on +-pwm_limit, configured from the wire's values and reset
// (shared.fuzzy_pid_uno.uno_controller).
ALEX_CONFIG_TIME bool fuzzy_pid_init(FuzzyPidUno &s, int16_t pwm_limit, const int32_t *gains_q16,
                                  int32_t ke_q16, int32_t kec_q16, const int32_t *scales_q16,
                                  bool fuzzy) {
    fuzzy_pid_blank(s, pwm_limit);
    const bool ok = fuzzy_pid_configure_q16(s, gains_q16, ke_q16, kec_q16, scales_q16, fuzzy,
                                            false);
    fuzzy_pid_reset(s, 0);
    return ok;
}

ALEX_CONFIG_TIME void fuzzy_pid_set_manual(FuzzyPidUno &s, int16_t output) {
    pid_uno_set_manual(s.pid, output);
}

ALEX_CONFIG_TIME void fuzzy_pid_set_auto(FuzzyPidUno &s, int32_t setpoint, int32_t measurement) {
    pid_uno_set_auto(s.pid, setpoint, measurement);
    s.last_error = s.pid.error;
    s.started = 1;
}

// One step: setpoint and measurement in ticks, the PWM out.
// Not inlined: the brain calls it for each wheel, and one copy keeps the flash small.
ALEX_HOT int16_t fuzzy_pid_update(FuzzyPidUno &s, int32_t setpoint, int32_t measurement) {
    const int16_t error = pid_uno_measure(s.pid, setpoint, measurement);
    const int16_t last_error = s.last_error;
    const uint8_t started = s.started;
    s.started = 1;
    s.last_error = error;
    if (!s.pid.auto_mode) return s.pid.output;
    if (s.fuzzy) {
        // the change of the error: only the fuzzy layer reads it
        const int16_t change = started ? sat_error((int32_t)error - last_error) : (int16_t)0;
        // Fuzzify: positions on the E and EC sets, then the cell and its 4 strengths.
        const int16_t ye = input_position(error, s.input_limit[0], s.input_m[0], ZERO_E_Q12,
                                          (N_E - 1) * 4096);
        const int16_t yec = input_position(change, s.input_limit[1], s.input_m[1],
                                           ZERO_EC_Q12, (N_EC - 1) * 4096);
        offsets_from_positions(ye, yec, s.offsets);
        fuzzy_pid_retune_step(s);
    }
    return pid_uno_step(s.pid);
}
}  // namespace alex_uno
#endif
