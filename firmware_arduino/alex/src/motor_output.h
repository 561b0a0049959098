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

namespace alex_uno {

class MotorOutput {
public:
    int16_t min_pwm;
    int16_t boost_pwm;
    int16_t slew_pwm_per_tick;
    int16_t pwm;

    MotorOutput() : pwm(0) { configure(0, 0, PWM_MAX); }

    void configure(int16_t min, int16_t boost, int16_t slew) {
        min_pwm = min;
        boost_pwm = boost;
        slew_pwm_per_tick = slew > 0 ? slew : PWM_MAX;
    }

    void stop() { pwm = 0; }

    // command: the controller's signed output (+ feedforward); returns (and keeps) the PWM.
    int16_t shape(int32_t command, bool wheel_moved) {
        if (command == 0) {
            pwm = 0;
            return 0;
        }
        int32_t magnitude = (command > 0 ? command : -command) + min_pwm;
        if (!wheel_moved && magnitude < boost_pwm) magnitude = boost_pwm;
        return slewed(magnitude, command > 0);
    }

    // Open loop: the operator's PWM, saturated and slew-limited, no compensation.
    int16_t pass_through(int16_t value) {
        if (value == 0) {
            pwm = 0;
            return 0;
        }
        return slewed(value > 0 ? value : -value, value > 0);
    }

private:
    int16_t slewed(int32_t magnitude, bool forward) {
        if (magnitude > PWM_MAX) magnitude = PWM_MAX;
        int32_t last_magnitude = 0;  // reversing: the old direction's drive is released at once
        if (pwm != 0 && (pwm > 0) == forward) last_magnitude = pwm > 0 ? pwm : -pwm;
        if (magnitude > last_magnitude + slew_pwm_per_tick)
            magnitude = last_magnitude + slew_pwm_per_tick;
        pwm = (int16_t)(forward ? magnitude : -magnitude);
        return pwm;
    }
};

}  // namespace alex_uno
#endif
