// The Uno's fuzzy self-tuning PID: a C++ port, operation for operation, of
// shared/fuzzy/uniform.py (closed-form centroid) and shared/fuzzy_pid_uno.py
// (FuzzyPIDUno). Hardware-free: it builds with avr-g++ and with the host g++.
// No division and no variable shift: every shift is a compile-time constant
// of the axis (the Axis structs of fuzzy_pid_uno_tables.h, made from shared/).
// Formats and the error bound: docs/fuzzy.md, "The Uno's integer path".
#ifndef ALEX_FUZZY_PID_UNO_H
#define ALEX_FUZZY_PID_UNO_H
#include <stdint.h>
#include "fuzzy_pid_uno_tables.h"

#define ALEX_INLINE static inline __attribute__((always_inline))
#define END_OF_PLAN 0x01u

namespace alex_uno {

static const int32_t ONE_Q12 = (int32_t)1 << TERM_FRACTION_BITS;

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

ALEX_INLINE int32_t sat32(int32_t v, int32_t lo, int32_t hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

ALEX_INLINE int16_t sat16(int32_t v, int16_t lo, int16_t hi) {
    return (int16_t)(v < lo ? lo : (v > hi ? hi : v));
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

ALEX_INLINE int32_t mul_shift(int16_t value, int16_t mantissa, uint8_t shift) {
    const int32_t product = mul16s(value, mantissa);
    return shift == 0 ? product : shr_round(product, shift);
}

// mantissa * signal / 2**shift in Q12, saturated; a negative shift is a left
// shift with a pre-limit (shared.fuzzy_pid_uno.scaled_term_q12).
ALEX_INLINE int32_t scaled_term_q12(int16_t mantissa, int16_t signal, int8_t shift) {
    const int32_t product = mul16s(mantissa, signal);
    int32_t value;
    if (shift > 0) {
        value = shr_round(product, (uint8_t)shift);
    } else if (shift == 0) {
        value = product;
    } else {
        const int32_t pre_limit = TERM_LIMIT_Q12 >> (uint8_t)(-shift);
        value = sat32(product, -pre_limit, pre_limit) * ((int32_t)1 << (uint8_t)(-shift));
    }
    // |product| < 2**29, so after a right shift of 2 or more, or the pre-limited
    // left shift, the value is already within the limit (shared/ saturates anyway).
    if (shift < 0 || shift >= 2) return value;
    return sat32(value, -TERM_LIMIT_Q12, TERM_LIMIT_Q12);
}

// round(x * y / 4096) for x, y <= 4096, as (4x * 4y + 2**15) >> 16: the same
// integer, and on the AVR the shift by 16 is a move of the high word.
ALEX_INLINE uint16_t mul_q12(uint16_t x, uint16_t y) {
    return (uint16_t)((mul16u((uint16_t)(x << 2), (uint16_t)(y << 2)) + 32768u) >> 16);
}

ALEX_INLINE uint16_t square_q12(uint16_t w) {
    return mul_q12(w, w);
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
            m3 = (int16_t)shr_round(moment, 1);
        }
    } else if (area < 16384u) {
        area <<= 1;
        m3 = (int16_t)shr_round(moment, 2);
    } else {
        m3 = (int16_t)shr_round(moment, 3);
    }
    const uint8_t index = (uint8_t)((uint8_t)(area >> 8) - 64u);
    const uint8_t fraction = (uint8_t)area;
    const uint16_t upper = ALEX_READ_WORD(&RECIP_Q28[index]);
    const uint8_t step = (uint8_t)(upper - ALEX_READ_WORD(&RECIP_Q28[index + 1]));  // <= 252
    const uint16_t reciprocal = upper - (uint16_t)(((uint16_t)step * fraction + 128u) >> 8);
    return (int16_t)shr_round(mul16s(m3, (int16_t)reciprocal), 14);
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
    return (uint8_t)((uint8_t)(__builtin_avr_swap(entry) >> 1) & 7u);   // entry >> 5
#else
    return (uint8_t)(entry >> 5);
#endif
}

// One output: the plan's entries (set k, the rule giving its strength, the rule
// giving its overlap with the entry before), then the closed form. A set whose
// rule has strength 0 adds 0 to every sum, as shared/ skips it.
// The moment about the centre in half-steps is sum (2k - last) * part minus
// sum (2k - 1 - last) * overlap = 2 K - last * area + sum overlap (+ the end
// sets' tips), with K = sum k * (part - overlap): one 16-bit multiply an entry,
// since 0 <= part - overlap <= 8192 and k <= 7.
ALEX_INLINE int16_t centroid(const uint8_t *plan, const CellTerms &t) {
    const uint8_t last = N_OUT_SETS - 1;
    uint16_t area = 0;
    uint16_t overlaps = 0;
    int16_t tips = 0;
    uint32_t k_sum = 0;
    for (uint8_t e = 0; e < 4; ++e) {
        const uint8_t entry = ALEX_READ_BYTE(plan + e);
        if (entry == END_OF_PLAN) break;
        const uint8_t k = set_of(entry);
        const RuleTerms &q = rule_at(t, entry & 0x18u);
        uint16_t part = q.half;
        if (k == 0 || k == last) {
            const uint16_t w = q.s;
            const uint16_t square = q.square;
            uint16_t cube = mul_q12(square, w);
#ifdef __AVR__
            // An empty asm that pins cube to registers. Measured: without it avr-gcc
            // 5.4 allocates the loop worse, and the median update is ~90 cycles slower.
            __asm__("" : "+r"(cube));
#endif
            const int16_t third = (int16_t)((mul16u(cube, 21846u) + 32768u) >> 16);
            const int16_t tip = (int16_t)(2 * ((int16_t)w - (int16_t)square + third));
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
static __attribute__((noinline)) void offsets_from_positions(int16_t ye, int16_t yec, int16_t *offsets) {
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
    const uint8_t *plan = &PLAN[i * (N_EC - 1) + m][(below << 2) | (left << 1) | third][0][0];
    offsets[0] = centroid(plan, t);
    offsets[1] = centroid(plan + 4, t);
    offsets[2] = centroid(plan + 8, t);
}

// The same for any positions, clamped first (UniformCentroid.evaluate_q12).
static inline void fuzzy_offsets(int32_t ye, int32_t yec, int16_t *offsets) {
    ye = sat32(ye, 0, (N_E - 1) * 4096);
    yec = sat32(yec, 0, (N_EC - 1) * 4096);
    offsets_from_positions((int16_t)ye, (int16_t)yec, offsets);
}

struct FuzzyPidUnoState {
    int16_t base[3];        // operator's base gains, mantissas at the axis exponents
    int16_t gains[3];       // the mantissas in use
    int16_t offsets[3];     // dKp, dKi, dKd: Q12 of h from each range's midpoint
    int16_t out_min, out_max;
    int32_t out_min_q12, out_max_q12;            // the limits in Q12, and the
    int32_t integral_min_q12, integral_max_q12;  // integral's (widened to 0)
    int16_t last_error, error, delta, output;
    int32_t last_measurement;
    int32_t integral_q12, p_q12, d_q12;
    uint8_t auto_mode, started;
};

ALEX_INLINE int16_t input_position(int16_t value, int16_t limit, int16_t mantissa,
                                   uint8_t shift, int16_t zero_q12, int16_t top_q12) {
    value = value < -limit ? (int16_t)-limit : (value > limit ? limit : value);
    const int32_t y = zero_q12 + mul_shift(value, mantissa, shift);
    return (int16_t)(y < 0 ? 0 : (y > top_q12 ? top_q12 : y));
}

template <class Axis>
ALEX_INLINE void retune(FuzzyPidUnoState &s) {
    s.gains[0] = sat16(s.base[0] + (int32_t)Axis::MID_KP
                       + mul_shift(s.offsets[Axis::OUT_KP], Axis::SLOPE_KP, Axis::SLOPE_SHIFT_KP),
                       Axis::MIN_KP, Axis::MAX_KP);
    s.gains[1] = sat16(s.base[1] + (int32_t)Axis::MID_KI
                       + mul_shift(s.offsets[Axis::OUT_KI], Axis::SLOPE_KI, Axis::SLOPE_SHIFT_KI),
                       Axis::MIN_KI, Axis::MAX_KI);
    s.gains[2] = sat16(s.base[2] + (int32_t)Axis::MID_KD
                       + mul_shift(s.offsets[Axis::OUT_KD], Axis::SLOPE_KD, Axis::SLOPE_SHIFT_KD),
                       Axis::MIN_KD, Axis::MAX_KD);
}

template <class Axis>
void fuzzy_pid_reset(FuzzyPidUnoState &s, int32_t measurement) {
    s.auto_mode = 1;
    s.started = 0;
    s.last_error = s.error = s.delta = 0;
    s.integral_q12 = s.p_q12 = s.d_q12 = 0;
    s.last_measurement = sat32(measurement, -INPUT_LIMIT, INPUT_LIMIT);
    s.output = sat16(0, s.out_min, s.out_max);
    s.offsets[0] = s.offsets[1] = s.offsets[2] = 0;
    retune<Axis>(s);
}

template <class Axis>
void fuzzy_pid_init(FuzzyPidUnoState &s, int16_t out_min, int16_t out_max) {
    s.out_min = out_min;
    s.out_max = out_max;
    s.out_min_q12 = (int32_t)out_min * ONE_Q12;
    s.out_max_q12 = (int32_t)out_max * ONE_Q12;
    s.integral_min_q12 = out_min < 0 ? s.out_min_q12 : 0;
    s.integral_max_q12 = out_max > 0 ? s.out_max_q12 : 0;
    s.base[0] = Axis::BASE_KP;
    s.base[1] = Axis::BASE_KI;
    s.base[2] = Axis::BASE_KD;
    fuzzy_pid_reset<Axis>(s, 0);
}

template <class Axis>
void fuzzy_pid_set_gain_mantissas(FuzzyPidUnoState &s, int16_t kp, int16_t ki, int16_t kd,
                                  bool bumpless) {
    s.base[0] = sat16(kp, Axis::MIN_KP, Axis::MAX_KP);
    s.base[1] = sat16(ki, Axis::MIN_KI, Axis::MAX_KI);
    s.base[2] = sat16(kd, Axis::MIN_KD, Axis::MAX_KD);
    retune<Axis>(s);
    if (bumpless && s.auto_mode) {
        const int32_t imin = s.integral_min_q12;
        const int32_t imax = s.integral_max_q12;
        const int32_t new_p = scaled_term_q12(s.gains[0], s.error, Axis::TERM_SHIFT_KP);
        const int32_t new_d = -scaled_term_q12(s.gains[2], s.delta, Axis::TERM_SHIFT_KD);
        const int32_t integral = sat32(s.integral_q12 + (s.p_q12 - new_p), imin, imax);
        s.integral_q12 = sat32(integral + (s.d_q12 - new_d), imin, imax);
        s.p_q12 = new_p;
        s.d_q12 = new_d;
    }
}

template <class Axis>
void fuzzy_pid_set_manual(FuzzyPidUnoState &s, int16_t output) {
    s.auto_mode = 0;
    s.output = sat16(output, s.out_min, s.out_max);
}

template <class Axis>
void fuzzy_pid_set_auto(FuzzyPidUnoState &s, int32_t setpoint, int32_t measurement) {
    setpoint = sat32(setpoint, -INPUT_LIMIT, INPUT_LIMIT);
    measurement = sat32(measurement, -INPUT_LIMIT, INPUT_LIMIT);
    s.error = sat16(setpoint - measurement, -ERROR_LIMIT, ERROR_LIMIT);
    s.last_error = s.error;
    s.started = 1;
    s.last_measurement = measurement;
    s.delta = 0;
    s.d_q12 = 0;
    s.p_q12 = scaled_term_q12(s.gains[0], s.error, Axis::TERM_SHIFT_KP);
    s.integral_q12 = sat32(((int32_t)s.output * ONE_Q12) - s.p_q12, s.integral_min_q12,
                           s.integral_max_q12);
    s.auto_mode = 1;
}

// One step: setpoint and measurement in ticks, the PWM out.
template <class Axis>
int16_t fuzzy_pid_update(FuzzyPidUnoState &s, int32_t setpoint, int32_t measurement) {
    setpoint = sat_input(setpoint);
    measurement = sat_input(measurement);
    const int16_t error = sat_error(setpoint - measurement);
    int16_t change = 0;
    if (s.started) change = sat_error((int32_t)error - s.last_error);
    s.started = 1;
    s.last_error = error;
    const int16_t delta = sat_error(measurement - s.last_measurement);
    s.last_measurement = measurement;
    s.delta = delta;
    if (!s.auto_mode) return s.output;
    s.error = error;

    // Fuzzify: positions on the E and EC sets, then the cell and its 4 strengths.
    const int16_t ye = input_position(error, Axis::LIMIT_E, Axis::MANTISSA_E,
                                      Axis::SHIFT_E, Axis::ZERO_E_Q12, (N_E - 1) * 4096);
    const int16_t yec = input_position(change, Axis::LIMIT_EC, Axis::MANTISSA_EC,
                                       Axis::SHIFT_EC, Axis::ZERO_EC_Q12, (N_EC - 1) * 4096);
    offsets_from_positions(ye, yec, s.offsets);
    retune<Axis>(s);

    // The PID step: derivative on measurement, anti-windup as PIDFixed.
    const int32_t p_q12 = scaled_term_q12(s.gains[0], error, Axis::TERM_SHIFT_KP);
    const int32_t d_q12 = -scaled_term_q12(s.gains[2], delta, Axis::TERM_SHIFT_KD);
    const int32_t increment_q12 = scaled_term_q12(s.gains[1], error, Axis::TERM_SHIFT_KI);
    const int32_t out_min_q12 = s.out_min_q12;
    const int32_t out_max_q12 = s.out_max_q12;
    int32_t integral_q12 = s.integral_q12;
    if (increment_q12 > 0) {
        int32_t ceiling_q12 = out_max_q12 - p_q12 - d_q12;
        if (ceiling_q12 < integral_q12) ceiling_q12 = integral_q12;
        integral_q12 += increment_q12;
        if (integral_q12 > ceiling_q12) integral_q12 = ceiling_q12;
    } else if (increment_q12 < 0) {
        int32_t floor_q12 = out_min_q12 - p_q12 - d_q12;
        if (floor_q12 > integral_q12) floor_q12 = integral_q12;
        integral_q12 += increment_q12;
        if (integral_q12 < floor_q12) integral_q12 = floor_q12;
    }
    integral_q12 = sat32(integral_q12, s.integral_min_q12, s.integral_max_q12);
    s.integral_q12 = integral_q12;
    s.p_q12 = p_q12;
    s.d_q12 = d_q12;
    s.output = sat16(shr_round(p_q12 + integral_q12 + d_q12, TERM_FRACTION_BITS),
                     s.out_min, s.out_max);
    return s.output;
}

}  // namespace alex_uno
#endif
