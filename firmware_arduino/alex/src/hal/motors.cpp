#include <avr/io.h>
#include "motors.h"
#include "pins.h"

namespace alex_hal {

static const int16_t PWM_MAX = 255;
// A compare register that holds its output high for the whole period.
static const uint8_t BRAKE_OCR = 0xFF;

void motors_init() {
    // Outputs already driven low by hal/reset.cpp, the drivers asleep; the
    // compare outputs stay disconnected until a wheel gets a non-zero PWM.
    TIMSK0 = 0;                          // no timer interrupt here: Timer2 is the one time base
    TCCR0A = _BV(WGM01) | _BV(WGM00);    // fast PWM, TOP 0xFF
    TCCR0B = _BV(CS01) | _BV(CS00);      // clk/64
    OCR0A = BRAKE_OCR;
    OCR0B = BRAKE_OCR;
    TIMSK1 = 0;
    TCCR1A = _BV(WGM10);                 // with WGM12: 8-bit fast PWM, TOP 0xFF
    TCCR1B = _BV(WGM12) | _BV(CS11) | _BV(CS10);
    OCR1A = BRAKE_OCR;
    OCR1B = BRAKE_OCR;
    // PWM 0 is both inputs high (brake), and the input not carrying the PWM
    // is a plain high pin: set once here, before the drivers wake.
    PORTD |= _BV(LEFT_IN1_BIT) | _BV(LEFT_IN2_BIT);
    PORTB |= _BV(RIGHT_IN1_BIT) | _BV(RIGHT_IN2_BIT);
    PORTB |= _BV(MOTOR_SLEEP_BIT);
}

// Slow decay (the DRV8833 datasheet's PWM control table): forward is IN1
// high with the PWM on IN2, so the bridge drives while IN2 is low and brakes
// while it is high; reverse is the mirror; 0 is both high, a brake. It is
// what the twin's plant models (docs/twin.md), and the wheel's speed follows
// the duty more linearly than in fast decay, where the off-time coasts.
// Non-inverting fast PWM at TOP 0xFF holds the input high for OCR + 1 of 256
// counts (all of them at 255): OCR = 255 - |pwm| drives for |pwm| of 256.
// The input not carrying the PWM gets BRAKE_OCR too, so that when it is next
// connected its first period (the compare register is double-buffered) is
// high, as its plain pin was, rather than an old duty cycle.
template <class Compare>
static inline void drive(int16_t pwm, bool reversed, volatile uint8_t &control,
                         volatile Compare &ocr_in1, uint8_t com_in1,
                         volatile Compare &ocr_in2, uint8_t com_in2) {
    if (reversed) pwm = (int16_t)-pwm;
    if (pwm > PWM_MAX) pwm = PWM_MAX;
    if (pwm < -PWM_MAX) pwm = -PWM_MAX;
    const uint8_t others = (uint8_t)(control & ~(com_in1 | com_in2));
    if (pwm > 0) {
        ocr_in1 = BRAKE_OCR;
        ocr_in2 = (Compare)(PWM_MAX - pwm);
        control = (uint8_t)(others | com_in2);
    } else if (pwm < 0) {
        ocr_in2 = BRAKE_OCR;
        ocr_in1 = (Compare)(PWM_MAX + pwm);
        control = (uint8_t)(others | com_in1);
    } else {
        control = others;                // both plain high pins: brake
        ocr_in1 = BRAKE_OCR;
        ocr_in2 = BRAKE_OCR;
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
