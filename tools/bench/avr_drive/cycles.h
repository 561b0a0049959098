// A 32-bit cycle counter for the drive benches: Timer1 at clk/1 and an
// overflow interrupt counting its wraps (a configuration or a SAVE takes
// longer than Timer1's 65,536 cycles).
#ifndef ALEX_BENCH_CYCLES_H
#define ALEX_BENCH_CYCLES_H
#include <avr/interrupt.h>
#include <avr/io.h>
#include <stdint.h>

static volatile uint16_t timer1_wraps;
ISR(TIMER1_OVF_vect) { ++timer1_wraps; }

static void cycles_init() {
    TCCR1A = 0;
    TCCR1B = _BV(CS10);
    TIMSK1 = _BV(TOIE1);
    sei();
}

// The count now; a wrap pending but not yet counted is taken into account.
static uint32_t cycles_now() {
    const uint8_t sreg = SREG;
    cli();
    uint16_t low = TCNT1;
    uint16_t wraps = timer1_wraps;
    if ((TIFR1 & _BV(TOV1)) && low < 0x8000) ++wraps;
    SREG = sreg;
    return ((uint32_t)wraps << 16) | low;
}

#endif
