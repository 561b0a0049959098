// The two motors: signed PWM (-255..255, the robot's left_pwm()/right_pwm())
// onto the DRV8833 inputs, in slow decay (drive and brake). Which input
// carries the PWM sets the direction; the other is a plain high pin, and 0 is
// both high: a brake (hal/pins.h). The brain already applies the minimum PWM
// and the slew limit; this layer only clamps to the timer's range.
//
// What the simavr harness reads: a wheel's PWM is 255 minus the compare
// register of the input whose compare output is connected (COM bits
// non-zero), positive on IN2 (OCR0A left, OCR1B right), negative on IN1
// (OCR0B left, OCR1A right); 0 when neither is connected.
#ifndef ALEX_HAL_MOTORS_H
#define ALEX_HAL_MOTORS_H
#include <stdint.h>

namespace alex_hal {

// Timers 0 and 1 in 8-bit fast PWM at 976.6 Hz, both wheels at 0, then the
// drivers woken.
void motors_init();
void motors_write(int16_t left_pwm, int16_t right_pwm);

}  // namespace alex_hal
#endif
