#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>
#include "clock.h"

#if F_CPU != 16000000UL
#error "the clock's OCR2A and the UART's UBRR assume a 16 MHz Uno"
#endif

namespace alex_hal {

static volatile uint32_t elapsed_ms;

void clock_init() {
    // Mode and clock first, then TOP: simavr applies the mode when the clock
    // starts and complains about a compare value written before (the chip
    // does not mind either order). The interrupt is off until all is set.
    TIMSK2 = 0;
    TCCR2A = _BV(WGM21);            // CTC, TOP = OCR2A, no compare outputs
    TCCR2B = _BV(CS22);             // clk/64 (Timer2's CS bits differ from Timer0's)
    OCR2A = 249;                    // 250 counts of 4 us
    TCNT2 = 0;
    TIFR2 = _BV(OCF2A);
    TIMSK2 = _BV(OCIE2A);
}

uint32_t clock_ms() {
    uint32_t copy;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { copy = elapsed_ms; }
    return copy;
}

uint32_t clock_ms_interrupts_off() { return elapsed_ms; }

}  // namespace alex_hal

ISR(TIMER2_COMPA_vect) {
    // A volatile read-modify-write of 4 bytes; the ISR is never interrupted.
    alex_hal::elapsed_ms = alex_hal::elapsed_ms + 1;
}

// identity_store.h's seed of a new robot id: the three timers' counts now.
// Called at the first HELLO a blank EEPROM sees, whose moment (to 4 us)
// the host's timing sets; the robot mixes in the ms as well.
uint32_t identity_seed() {
    return (uint32_t)TCNT2 << 16 ^ (uint32_t)TCNT1 << 8 ^ TCNT0;
}
