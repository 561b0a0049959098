// The Uno's PID step: a C++ port, operation for operation, of shared/pid_uno.py
// (PIDUno). Each gain is an int16 mantissa at a binary point fixed in advance
// (KP_FRACTION_BITS, ... in pid_uno_formats.h, generated from shared/), so the
// terms' shifts are compile-time constants and SET_GAINS changes only mantissas.
// Refinements, as shared/: derivative on measurement (a setpoint step gives no
// kick), conditional integration and an integral clamp (anti-windup), bumpless
// gain changes and bumpless manual -> auto. Hardware-free.
#ifndef ALEX_PID_UNO_H
#define ALEX_PID_UNO_H
#include <stdint.h>
#include "fixed_uno.h"

namespace alex_uno {

struct PidUno {
    int16_t gains[3];       // kp, ki, kd mantissas in use
    int16_t out_min, out_max;
    int32_t out_min_q16, out_max_q16;            // the limits in Q12, and the
    int32_t integral_min_q16, integral_max_q16;  // integral's (widened to 0)
    int16_t error, delta, output;
    int32_t last_measurement;
    int32_t integral_q16, p_q16, d_q16;
    uint8_t auto_mode;
};

ALEX_CONFIG_TIME void pid_uno_reset(PidUno &s, int32_t measurement) {
    s.auto_mode = 1;
    s.error = s.delta = 0;
    s.integral_q16 = s.p_q16 = s.d_q16 = 0;
    s.last_measurement = sat32(measurement, -INPUT_LIMIT, INPUT_LIMIT);
    s.output = sat16(0, s.out_min, s.out_max);
}

// The output's limits, and the integral's (pid_uno_init's first half).
static inline void pid_uno_limits(PidUno &s, int16_t out_min, int16_t out_max) {
    s.out_min = out_min;
    s.out_max = out_max;
    s.out_min_q16 = (int32_t)out_min * TERM_ONE;
    s.out_max_q16 = (int32_t)out_max * TERM_ONE;
    s.integral_min_q16 = out_min < 0 ? s.out_min_q16 : 0;
    s.integral_max_q16 = out_max > 0 ? s.out_max_q16 : 0;
}

static inline void pid_uno_init(PidUno &s, int16_t out_min, int16_t out_max) {
    pid_uno_limits(s, out_min, out_max);
    s.gains[0] = s.gains[1] = s.gains[2] = 0;
    pid_uno_reset(s, 0);
}

// A term's change into the integral, within the integral's limits.
ALEX_CONFIG_TIME void pid_uno_fold(PidUno &s, int32_t change_q16) {
    s.integral_q16 = sat32(s.integral_q16 + change_q16, s.integral_min_q16, s.integral_max_q16);
}

// New gains (k[0..2]: kp, ki, kd) from the next step on. Bumpless: the P and
// D change goes into the integral, so the last output stands (SET_GAINS may
// come mid-motion). Configuration time: one copy, a loop.
ALEX_CONFIG_TIME void pid_uno_set_gain_array(PidUno &s, const int16_t *k, bool bumpless) {
    for (uint8_t g = 0; g < 3; ++g) {
        ALEX_OPAQUE(g);
        s.gains[g] = sat16_small(k[g], -MANTISSA_LIMIT, MANTISSA_LIMIT);
    }
    if (bumpless && s.auto_mode) {
        const int32_t new_p = scaled_term_q16_small(s.gains[0], s.error, TERM_SHIFT_KP);
        const int32_t new_d = -scaled_term_q16_small(s.gains[2], s.delta, TERM_SHIFT_KD);
        pid_uno_fold(s, s.p_q16 - new_p);
        pid_uno_fold(s, s.d_q16 - new_d);
        s.p_q16 = new_p;
        s.d_q16 = new_d;
    }
}

static inline void pid_uno_set_gains(PidUno &s, int16_t kp, int16_t ki, int16_t kd,
                                     bool bumpless) {
    const int16_t k[3] = {kp, ki, kd};
    pid_uno_set_gain_array(s, k, bumpless);
}

static inline void pid_uno_set_manual(PidUno &s, int16_t output) {
    s.auto_mode = 0;
    s.output = sat16(output, s.out_min, s.out_max);
}

// Bumpless manual -> auto: the integral takes what P leaves of the held output.
static inline void pid_uno_set_auto(PidUno &s, int32_t setpoint, int32_t measurement) {
    setpoint = sat32(setpoint, -INPUT_LIMIT, INPUT_LIMIT);
    measurement = sat32(measurement, -INPUT_LIMIT, INPUT_LIMIT);
    s.error = sat16(setpoint - measurement, -ERROR_LIMIT, ERROR_LIMIT);
    s.last_measurement = measurement;
    s.delta = 0;
    s.d_q16 = 0;
    s.p_q16 = scaled_term_q16_small(s.gains[0], s.error, TERM_SHIFT_KP);
    s.integral_q16 = sat32(((int32_t)s.output * TERM_ONE) - s.p_q16, s.integral_min_q16,
                           s.integral_max_q16);
    s.auto_mode = 1;
}

// The first half of a step: this step's error (returned) and the measurement's
// change; the terms are not touched (a fuzzy tuner sets the gains in between).
ALEX_INLINE int16_t pid_uno_measure(PidUno &s, int32_t setpoint, int32_t measurement) {
    setpoint = sat_input(setpoint);
    measurement = sat_input(measurement);
    const int16_t error = sat_error(setpoint - measurement);
    s.delta = sat_error(measurement - s.last_measurement);
    s.last_measurement = measurement;
    if (s.auto_mode) s.error = error;
    return error;
}

// The second half: the terms and the output with the gains in use.
ALEX_INLINE int16_t pid_uno_step(PidUno &s) {
    if (!s.auto_mode) return s.output;
    const int16_t error = s.error;
    const int32_t p_q16 = scaled_term_q16(s.gains[0], error, TERM_SHIFT_KP);
    const int32_t d_q16 = -scaled_term_q16(s.gains[2], s.delta, TERM_SHIFT_KD);
    const int32_t increment_q16 = scaled_term_q16(s.gains[1], error, TERM_SHIFT_KI);
    // Anti-windup (shared.pid.integrate_within): never integrate further into
    // saturation than the output limit needs, then clamp the integral.
    int32_t integral_q16 = s.integral_q16;
    if (increment_q16 > 0) {
        int32_t ceiling_q16 = s.out_max_q16 - p_q16 - d_q16;
        if (ceiling_q16 < integral_q16) ceiling_q16 = integral_q16;
        integral_q16 += increment_q16;
        if (integral_q16 > ceiling_q16) integral_q16 = ceiling_q16;
    } else if (increment_q16 < 0) {
        int32_t floor_q16 = s.out_min_q16 - p_q16 - d_q16;
        if (floor_q16 > integral_q16) floor_q16 = integral_q16;
        integral_q16 += increment_q16;
        if (integral_q16 < floor_q16) integral_q16 = floor_q16;
    }
    integral_q16 = sat32(integral_q16, s.integral_min_q16, s.integral_max_q16);
    s.integral_q16 = integral_q16;
    s.p_q16 = p_q16;
    s.d_q16 = d_q16;
    // |p + i + d| < 2**30 (each term within TERM_LIMIT_Q16 < 2**28, the integral
    // within the output's limits), so the rounded quotient is an int16
    static_assert(TERM_FRACTION_BITS == 16, "the output is the rounded high word");
    s.output = sat16(round_high_word(p_q16 + integral_q16 + d_q16), s.out_min, s.out_max);
    return s.output;
}

// One step: setpoint and measurement in ticks, the PWM out.
static inline int16_t pid_uno_update(PidUno &s, int32_t setpoint, int32_t measurement) {
    pid_uno_measure(s, setpoint, measurement);
    return pid_uno_step(s);
}

}  // namespace alex_uno
#endif
