#include <avr/io.h>
#include "motors.h"
#include "pins.h"

namespace alex_hal {

static const int16_t PWM_MAX = 255;

void motors_init() {
    // Outputs already driven low by hal/reset.cpp; the compare outputs stay
    // disconnected until a wheel gets a non-zero PWM.
    TIMSK0 = 0;                          // no timer interrupt here: Timer2 is the one time base
    TCCR0A = _BV(WGM01) | _BV(WGM00);    // fast PWM, TOP 0xFF
    TCCR0B = _BV(CS01) | _BV(CS00);      // clk/64
    OCR0A = 0;
    OCR0B = 0;
    TIMSK1 = 0;
    TCCR1A = _BV(WGM10);                 // with WGM12: 8-bit fast PWM, TOP 0xFF
    TCCR1B = _BV(WGM12) | _BV(CS11) | _BV(CS10);
    OCR1A = 0;
    OCR1B = 0;
    PORTB |= _BV(MOTOR_SLEEP_BIT);
}

// The input not carrying the PWM also gets OCR 0, so that when it is next
// connected its first period (the compare register is double-buffered) is
// not an old duty cycle.
template <class Compare>
static inline void drive(int16_t pwm, bool reversed, volatile uint8_t &control,
                         volatile Compare &ocr_in1, uint8_t com_in1,
                         volatile Compare &ocr_in2, uint8_t com_in2) {
    if (reversed) pwm = (int16_t)-pwm;
    if (pwm > PWM_MAX) pwm = PWM_MAX;
    if (pwm < -PWM_MAX) pwm = -PWM_MAX;
    const uint8_t others = (uint8_t)(control & ~(com_in1 | com_in2));
    if (pwm > 0) {
        ocr_in2 = 0;
        ocr_in1 = (Compare)pwm;
        control = (uint8_t)(others | com_in1);
    } else if (pwm < 0) {
        ocr_in1 = 0;
        ocr_in2 = (Compare)-pwm;
        control = (uint8_t)(others | com_in2);
    } else {
        control = others;                // both inputs low: coast
        ocr_in1 = 0;
        ocr_in2 = 0;
    }
}

void motors_write(int16_t left_pwm, int16_t right_pwm) {
    // Timer1's compare registers are written whole (16 bits): writing only
    // the low byte would copy the shared TEMP register into the high byte, and
    // any value above TOP (255) is a 100 % duty cycle.
    drive(left_pwm, LEFT_MOTOR_REVERSED, TCCR0A, OCR0B, _BV(COM0B1), OCR0A, _BV(COM0A1));
    drive(right_pwm, RIGHT_MOTOR_REVERSED, TCCR1A, OCR1A, _BV(COM1A1), OCR1B, _BV(COM1B1));
}

}  // namespace alex_hal
