// The brain's wheel controllers: a port of shared/drive/controllers.py's
// WheelController (the Uno's integer PID, fuzzy-tuned or not: fuzzy_pid_uno.h)
// for each axis and wheel, as DriveBrain holds them (controllers[axis][wheel]).
//
// RAM is what the Uno is short of, so the four controllers are kept as two,
// one per wheel, holding the current axis's gains (DriveBrain::axis). That
// is the same integers, not an approximation: a controller's configuration is
// a function of its gains alone (configure_q16), the other axis's controllers
// run only after the motion that starts them has reset them (_start), and
// their gains are in DriveBrain::gains; so starting a motion configures both
// wheels from that axis's gains and resets them, as shared/'s reset() of a
// controller that the last set_gains configured.
#ifndef ALEX_WHEEL_CONTROLLER_H
#define ALEX_WHEEL_CONTROLLER_H
#include <stdint.h>
#ifndef __AVR__
#include <stdlib.h>
#include <string.h>
#endif
#include "drive_config.h"
#include "drive_types.h"
#include "fuzzy_pid_uno.h"

namespace alex_uno {

// A controller blank and reset (fuzzy_pid_blank(s, PWM_MAX), then
// fuzzy_pid_reset(s, 0)), field by field: out on +-PWM_MAX and the
// integral's limits the same, positions unscaled, input limits ERROR_LIMIT,
// the fuzzy layer on, in auto mode; every gain, range, offset and term 0.
static const FuzzyPidUno BLANK_CONTROLLER ALEX_PROGMEM = {
    {{0, 0, 0}, (int16_t)-PWM_MAX, PWM_MAX, -(int32_t)PWM_MAX * TERM_ONE, (int32_t)PWM_MAX * TERM_ONE,
     -(int32_t)PWM_MAX * TERM_ONE, (int32_t)PWM_MAX * TERM_ONE, 0, 0, 0, 0, 0, 0, 0, 1},
    {0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {1, 1}, {ERROR_LIMIT, ERROR_LIMIT}, {0, 0, 0}, 0, 0, 1,
};

class WheelControllers {
public:
    FuzzyPidUno wheel[2];  // left, right: the current axis's controllers

    WheelControllers() {
        const Gains g = default_gains();
        for (uint8_t w = 0; w < 2; ++w)
            fuzzy_pid_init(wheel[w], PWM_MAX, g.axis_q16(AXIS_FORWARD), g.ke_q16, g.kec_q16,
                           g.scale_q16, g.fuzzy != 0);
    }

    // The controllers before their first configuration (fuzzy_pid_init
    // without its configuration, which set_gains does): the configuration and
    // reset that follow leave the same bytes as that of a default-built pair
    // (fuzzy_pid_configure_q16 writes every field fuzzy_pid_init's
    // configuration wrote, and reads none of them but the offsets, 0 in both).
    // Both are copied from BLANK_CONTROLLER, that state's bytes in flash
    // (one copy loop: smaller than fuzzy_pid_blank's stores); the host build
    // checks the image against fuzzy_pid_blank and fuzzy_pid_reset each time.
    explicit WheelControllers(Blank) {}
    void blank() {
        const uint8_t *image = (const uint8_t *)&BLANK_CONTROLLER;
        uint8_t *bytes = (uint8_t *)wheel;
        static_assert(sizeof wheel < 256, "a byte counts the controllers' bytes");
        for (uint8_t i = 0; i < sizeof wheel; ++i) {
            const uint8_t at = (uint8_t)(i < sizeof wheel[0] ? i : i - sizeof wheel[0]);
            bytes[i] = ALEX_READ_BYTE(image + at);
        }
#ifndef __AVR__
        FuzzyPidUno expected;
        fuzzy_pid_blank(expected, PWM_MAX);
        fuzzy_pid_reset(expected, 0);
        if (memcmp(&expected, &wheel[0], sizeof expected) != 0) abort();
#endif
    }

    // Whether both axes' controllers can hold these gains (set_gains' trial:
    // nothing is changed when they cannot).
    bool fits(const Gains &g) const {
        FuzzyPidUno trial = wheel[0];
        return configure(trial, g, AXIS_FORWARD, false) && configure(trial, g, AXIS_STEERING, false);
    }

    // New gains for the current axis's two controllers, bumpless while its
    // motion runs (the other axis's apply at its next start).
    void apply(const Gains &g, uint8_t axis, bool bumpless) {
        configure(wheel[0], g, axis, bumpless);
        configure(wheel[1], g, axis, bumpless);
    }

    // A motion on axis starts: its controllers, as the last gains left them, reset.
    // The two wheels' controllers are built alike (the same output limits,
    // gains and inputs), and a configuration without bumpless and a reset
    // leave nothing of the past in them; so once the left one is configured and
    // reset, the right one is the same bytes: it is copied, not built again
    // (the configuration's two 32-bit divisions, once instead of twice: a
    // GOTO_SETPOINT starts its straight leg inside a control tick).
    __attribute__((noinline)) void start(const Gains &g, uint8_t axis) {
        configure(wheel[0], g, axis, false);
        fuzzy_pid_reset(wheel[0], 0);
        wheel[1] = wheel[0];
    }

    int32_t update(uint8_t w, int32_t setpoint_ticks, int32_t measured_ticks) {
        return fuzzy_pid_update(wheel[w], setpoint_ticks, measured_ticks);
    }

    // Gain g (0 kp, 1 ki, 2 kd) of the left wheel in use at its last step, in
    // Q16.16 (WheelController.gains_q16: telemetry).
    int32_t left_gain_q16(uint8_t g) const { return gain_q16(wheel[0].pid.gains[g], g); }

    // GET_GAINS: each axis's base gains as its controllers hold them.
    void applied(Gains &out) const {
        FuzzyPidUno trial = wheel[0];
        for (uint8_t axis = 0; axis < 2; ++axis) {
            ALEX_OPAQUE(axis);  // one copy of the body, not one per axis
            configure(trial, out, axis, false);
            int32_t *q16 = out.pid_q16 + (axis == AXIS_FORWARD ? 0 : 3);
            for (uint8_t g = 0; g < 3; ++g) {
                ALEX_OPAQUE(g);
                q16[g] = gain_q16(trial.base[g], g);
            }
        }
    }

private:
    __attribute__((noinline)) static bool configure(FuzzyPidUno &s, const Gains &g, uint8_t axis, bool bumpless) {
        return fuzzy_pid_configure_q16_body(s, g.axis_q16(axis), g.ke_q16, g.kec_q16, g.scale_q16,
                                            g.fuzzy != 0, bumpless);
    }

    // q16_from_mantissa: a mantissa at gain g's binary point, in Q16.16 (exact).
    static int32_t gain_q16(int16_t mantissa, uint8_t g) {
        const uint8_t bits = g == 0 ? KP_FRACTION_BITS : (g == 1 ? KI_FRACTION_BITS : KD_FRACTION_BITS);
        return (int32_t)mantissa * ((int32_t)1 << (16 - bits));
    }
};

}  // namespace alex_uno
#endif
