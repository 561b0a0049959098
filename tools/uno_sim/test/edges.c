// uno_sim test program: INT0 (PD2, pulled up) counts rising edges while the
// CPU sleeps in idle mode between them; the main loop also writes PORTD
// (PD7 as an output) after every wake-up, which in plain simavr re-asserts the
// pull-up on PD2 and would fake edges.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

volatile uint16_t rising_edges;
volatile uint16_t wakeups;

ISR(INT0_vect) { rising_edges++; }

int main(void) {
    DDRD = _BV(PD7);
    PORTD = _BV(PD2);                 // pull-up on INT0
    EICRA = _BV(ISC01) | _BV(ISC00);  // rising edge
    EIMSK = _BV(INT0);
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();
    for (;;) {
        sleep_mode();
        wakeups++;
        PORTD ^= _BV(PD7);
    }
    return 0;
}
