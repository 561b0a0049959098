// From a controller's command to one wheel's signed PWM: a port, operation for
// operation, of shared/drive/motor_output.py. In this order: deadband
// compensation (a non-zero command starts at min_pwm, below which the motor
// does not turn, seed §2.1), a start boost for a wheel that did not move last
// tick (stiction), saturation to +-PWM_MAX, then a slew limit on rising
// magnitude only (a drop toward 0 is the safe direction and never delayed).
#ifndef ALEX_MOTOR_OUTPUT_H
#define ALEX_MOTOR_OUTPUT_H
#include <stdint.h>
#include "drive_config.h"
#include "drive_fixed.h"

namespace alex_uno {

class MotorOutput {
public:
    int16_t min_pwm;
    int16_t boost_pwm;
    int16_t slew_pwm_per_tick;
    int16_t pwm;

    MotorOutput() : pwm(0) { configure(0, 0, PWM_MAX); }
    explicit MotorOutput(Blank) {}  // the owner sets the fields (DriveBrain::blank)

    void configure(int16_t min, int16_t boost, int16_t slew) {
        min_pwm = min;
        boost_pwm = boost;
        // A slew of PWM_MAX or more never limits (a magnitude is <= PWM_MAX):
        // kept as PWM_MAX, so that the slew test is 16-bit.
        slew_pwm_per_tick = slew > 0 && slew < PWM_MAX ? slew : PWM_MAX;
    }

    void stop() { pwm = 0; }

    // command: the controller's signed output (+ feedforward); returns (and keeps) the PWM.
    // min_pwm and boost_pwm >= 0 (the brain's are a deadband and a boost of
    // 0..255): then a magnitude beyond MAGNITUDE_CAP ends as PWM_MAX, as it
    // would uncapped, and the rest is 16-bit arithmetic.
    int16_t shape(int32_t command, bool wheel_moved) {
        if (command == 0) {
            pwm = 0;
            return 0;
        }
        const bool forward = command > 0;
        const uint32_t size = forward ? (uint32_t)command : 0u - (uint32_t)command;
        uint16_t magnitude = (uint16_t)((size < MAGNITUDE_CAP ? (uint16_t)size : MAGNITUDE_CAP)
                                        + (uint16_t)min_pwm);  // <= 2**14 + 2**15
        if (!wheel_moved && magnitude < (uint16_t)boost_pwm) magnitude = (uint16_t)boost_pwm;
        return slewed(magnitude, forward);
    }

    // Open loop: the operator's PWM, saturated and slew-limited, no compensation.
    int16_t pass_through(int16_t value) {
        if (value == 0) {
            pwm = 0;
            return 0;
        }
        return slewed((uint16_t)(value > 0 ? value : -(int32_t)value), value > 0);
    }

private:
    static const uint16_t MAGNITUDE_CAP = 1u << 14;  // > PWM_MAX

    int16_t slewed(uint16_t magnitude, bool forward) {
        int16_t m = magnitude > (uint16_t)PWM_MAX ? (int16_t)PWM_MAX : (int16_t)magnitude;
        int16_t last_magnitude = 0;  // reversing: the old direction's drive is released at once
        if (pwm != 0 && (pwm > 0) == forward) last_magnitude = pwm > 0 ? pwm : (int16_t)-pwm;
        // last_magnitude and the slew <= PWM_MAX: the sum fits 16 bits
        if (m > last_magnitude + slew_pwm_per_tick)
            m = (int16_t)(last_magnitude + slew_pwm_per_tick);
        pwm = forward ? m : (int16_t)-m;
        return pwm;
    }
};

}  // namespace alex_uno
#endif
