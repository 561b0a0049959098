// uno_sim test program: a stand-in for the sketch's loop and its markers
// (firmware_arduino/alex/src/hal/markers.h): Timer2 interrupts every 1 ms
// (CTC, clk/64, OCR2A 249), the CPU sleeps in idle mode between them, and each
// wake-up runs a "tick" with TICK (PC0) high: 1,000 cycles of work, or 4,000
// on every 10th millisecond (a control tick), which also raises CONTROL (PC1)
// before TICK falls.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

volatile uint16_t clock_ms;

ISR(TIMER2_COMPA_vect) { clock_ms++; }

static void busy(uint16_t quarter_thousands) {
    // 4 cycles a turn: 250 turns are 1,000 cycles
    for (uint16_t q = 0; q < quarter_thousands; ++q) {
        __asm__ volatile(
            "ldi r24, 250\n\t"
            "1: nop\n\t"
            "dec r24\n\t"
            "brne 1b\n\t"
            : : : "r24");
    }
}

int main(void) {
    PORTC &= (uint8_t)~(_BV(PC0) | _BV(PC1));
    DDRC |= _BV(PC0) | _BV(PC1);
    TCCR2A = _BV(WGM21);
    TCCR2B = _BV(CS22);          // clk/64
    OCR2A = 249;
    TIMSK2 = _BV(OCIE2A);
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();
    uint16_t last = 0;
    for (;;) {
        cli();
        const uint16_t now = clock_ms;
        sei();
        if (now != last) {
            last = now;
            const uint8_t control = now % 10 == 0;
            PORTC &= (uint8_t)~_BV(PC1);
            PORTC |= _BV(PC0);
            busy(control ? 4 : 1);
            if (control) PORTC |= _BV(PC1);
            PORTC &= (uint8_t)~_BV(PC0);
        }
        sleep_mode();
    }
    return 0;
}
