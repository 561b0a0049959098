// The first code after any reset (power-on, the reset button, the bootloader
// jumping in, the watchdog): before RAM is initialised, before the C++
// constructors and main(), the motor inputs are driven low, the drivers put
// to sleep and the watchdog turned off.
//
// Why .init3: after a watchdog reset the watchdog stays enabled at its
// shortest timeout (15 ms) until software clears WDRF in MCUSR; without this
// the board would reset again during start-up, for ever (avr-libc's
// <avr/wdt.h> documentation recommends exactly this place).
#include <avr/io.h>
#include <avr/wdt.h>
#include "pins.h"

extern "C" void alex_reset_safe(void) __attribute__((naked, used, section(".init3")));

void alex_reset_safe(void) {
    using namespace alex_hal;
    // A jump to the reset vector (not a hardware reset) keeps the timers'
    // settings, so the compare outputs are disconnected explicitly too.
    // The drivers asleep first: until then each input is at its port latch,
    // which set-up left high (both high: the bridge brakes), never low while
    // awake (coast, which the twin's plant does not model at PWM 0).
    TCCR0A = 0;
    TCCR1A = 0;
    PORTB &= (uint8_t)~(_BV(RIGHT_IN1_BIT) | _BV(RIGHT_IN2_BIT) | _BV(MOTOR_SLEEP_BIT));
    DDRB |= _BV(RIGHT_IN1_BIT) | _BV(RIGHT_IN2_BIT) | _BV(MOTOR_SLEEP_BIT);
    PORTD &= (uint8_t)~(_BV(LEFT_IN1_BIT) | _BV(LEFT_IN2_BIT));
    DDRD |= _BV(LEFT_IN1_BIT) | _BV(LEFT_IN2_BIT);
    MCUSR = 0;
    wdt_disable();
}
