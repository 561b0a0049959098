// uno_sim test program: the sketch's loop shape around the REAL sleep and
// clock of the firmware (firmware_arduino/alex/src/hal/sleep.h, clock.cpp),
// with the 1 ms interrupt made to fire inside passes at every offset
// (tests/test_firmware_sleep_race.py). Built three times (tools/uno_sim/
// Makefile): sleep_race.elf with idle_until_interrupt and a pending check
// shaped like alex.ino's (the ms changed since the pass read it, or the other
// wake-up came); and two negative controls, sleep_race_racy.elf
// (-DSLEEP_RACE_RACY), the old pattern, sleep_mode() after the pass without a
// check, and sleep_race_unguarded.elf (-DSLEEP_RACE_UNGUARDED), the check made
// with interrupts on and then sleep_mode(), which leaves the race a window of
// a few cycles between the check and the sleep.
//
// Each pass: PASS (PC0) high, read the ms, put its low 2 bits on MS0/MS1
// (PC2, PC3), busy-work, PASS low, then sleep as the build says.
//
// The passes come in pairs. A short pass (200 cycles of work) arms a one-shot
// wake-up at a chosen phase of the ms: Timer1's compare B (Timer1 in CTC at
// 16,000 cycles, the ms's period, so a fixed phase against Timer2), standing
// in for the sketch's received byte. Its ISR disarms it, so it wakes the CPU
// once and cannot wake it again after the next pass (which would hide the
// race, as the sketch's UART interrupts do). The pass it wakes is a long one:
// it starts at that phase and works until a chosen number of cycles after the
// next ms (or before it), so the ms's interrupt comes inside it at an offset
// from its start set by the phase and at an offset from its end set by the
// length. Neither pass of a pair spans two interrupts. The phase and the
// offset step independently (below); SWEPT (PC1) rises, and stays high, when
// the offsets have gone through all their values once.
//
// The harness sees each ms interrupt on OC2A (PB3), which Timer2 toggles at
// the compare match that raises the clock's interrupt (clock.cpp sets no
// compare output; this program adds it, and changes nothing else of Timer2).
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include <stdint.h>
#include "hal/clock.h"
#include "hal/sleep.h"

using namespace alex_hal;

static const uint16_t CYCLES_PER_MS = 16000;
static const uint16_t SHORT_WORK = 200;
// The long pass's start, in cycles of Timer1's ms: PHASE_MIN + k * PHASE_STEP,
// modulo PHASE_SPAN (PHASE_STEP and PHASE_SPAN share no factor).
static const uint16_t PHASE_MIN = 500;
static const uint16_t PHASE_SPAN = 15300;
static const uint16_t PHASE_STEP = 1237;
// Where its end lands, in cycles after the next ms's compare match (give or
// take the pass's constant overheads): FINE values in 1-cycle steps from
// END_MIN (across the pass's end, its sleep check and its sleep), then
// END_STEP steps up to END_MAX (across the rest of the pass), then again.
static const int16_t END_MIN = -250;
static const uint16_t FINE = 400;
static const uint16_t END_STEP = 11;
static const int16_t END_MAX = 14500;

static volatile bool phase_woken;   // set by the one-shot wake-up
static bool armed;

ISR(TIMER1_COMPB_vect) {
    TIMSK1 = 0;
    phase_woken = true;
}

// Exactly `cycles` cycles from its first instruction to its return's start,
// give or take a constant (the call and the set-up): 4 a turn of
// "sbiw; brne", and the remainder's two low bits as 1 and 2 extra cycles.
static void __attribute__((noinline)) busy(uint16_t cycles) {
    uint16_t turns = cycles >> 2;
    if (!turns) turns = 1;
    __asm__ volatile(
        "sbrc %A[n], 0\n\t"     // bit 0: 3 cycles if set, 2 if clear
        "rjmp .+0\n\t"
        "sbrc %A[n], 1\n\t"     // bit 1: 6 cycles if set, 4 if clear
        "rjmp .+0\n\t"
        "sbrc %A[n], 1\n\t"
        "rjmp .+0\n\t"
        "1: sbiw %[t], 1\n\t"
        "brne 1b\n\t"
        : [t] "+w"(turns)
        : [n] "r"(cycles));
}

static inline void ms_bits(uint32_t ms) {
    PORTC = (uint8_t)((PORTC & ~(_BV(PC2) | _BV(PC3))) | ((uint8_t)(ms & 3) << PC2));
}

static void arm(uint16_t phase) {
    OCR1B = phase;
    TIFR1 = _BV(OCF1B);
    TIMSK1 = _BV(OCIE1B);
    armed = true;
}

int main() {
    PORTC &= (uint8_t)~(_BV(PC0) | _BV(PC1) | _BV(PC2) | _BV(PC3));
    DDRC |= _BV(PC0) | _BV(PC1) | _BV(PC2) | _BV(PC3);
    clock_init();
    // The observer: OC2A toggles at each compare match (CTC's TOP), the cycle
    // the clock's interrupt flag is set.
    TCCR2A |= _BV(COM2A0);
    DDRB |= _BV(PB3);
    // Timer1: CTC on OCR1A, clk/1, a period of one ms; compare B is the
    // one-shot wake-up (its interrupt is off until armed).
    TCCR1A = 0;
    TCCR1B = _BV(WGM12) | _BV(CS10);
    OCR1A = CYCLES_PER_MS - 1;
    TCNT1 = 0;
    set_sleep_mode(SLEEP_MODE_IDLE);
    sei();
    uint16_t phase = PHASE_MIN;
    uint16_t k = 0;
    for (;;) {
        PORTC |= _BV(PC0);
        const uint32_t now_ms = clock_ms();
        ms_bits(now_ms);
        uint16_t work = SHORT_WORK;
        if (phase_woken) {
            // the long pass: from `phase` to `end` cycles after the next ms
            phase_woken = false;
            armed = false;
            int16_t end = k < FINE ? END_MIN + (int16_t)k
                                   : END_MIN + (int16_t)FINE + (int16_t)((k - FINE) * END_STEP);
            if (end > END_MAX) {
                PORTC |= _BV(PC1);
                k = 0;
                end = END_MIN;
            }
            ++k;
            const int16_t cycles = (int16_t)(CYCLES_PER_MS - phase) + end;
            work = cycles < 8 ? 8 : (uint16_t)cycles;
            phase += PHASE_STEP;
            if (phase >= PHASE_MIN + PHASE_SPAN) phase -= PHASE_SPAN;
        } else if (!armed) {
            arm(phase);
        }
        busy(work);
        PORTC &= (uint8_t)~_BV(PC0);
#if defined(SLEEP_RACE_RACY)
        // The old loop: it read the clock, worked, and slept; an interrupt
        // that came during the pass is slept through until the next one.
        sleep_mode();
#elif defined(SLEEP_RACE_UNGUARDED)
        // The check without cli(): an interrupt between it and the sleep
        // instruction is slept through.
        if (clock_ms() == now_ms && !phase_woken) sleep_mode();
#else
        // alex.ino's: sleep only if no millisecond (and no other wake-up, its
        // received byte) came during the pass.
        idle_until_interrupt(
            [now_ms]() { return clock_ms_interrupts_off() != now_ms || phase_woken; });
#endif
    }
}
