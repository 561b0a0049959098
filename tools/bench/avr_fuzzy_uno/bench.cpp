// AVR cycle benchmark and replay of the Uno fuzzy-PID path on an ATmega328P
// (simavr). bench_data.h (made by tools/bench/avr_fuzzy_uno.py from
// tests/vectors/fuzzy_pid_uno.json) holds every step of the golden cases.
// Each update is timed with Timer1 at clk/1; the empty measurement's cost is
// subtracted; updates in manual mode (which return at once) are not timed.
// Prints "T case cycles" per timed update and "H case hash" per case
// over UART0; simavr prints the UART and quits at the final sleep.
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include "../../../firmware_arduino/alex/src/fuzzy_pid_uno.h"
#include "bench_data.h"
#include "avr_uart.h"

using namespace alex_uno;

static FuzzyPidUnoState state;

__attribute__((noinline)) int16_t update_forward(int32_t sp, int32_t m) {
    return fuzzy_pid_update<AxisForward>(state, sp, m);
}
__attribute__((noinline)) int16_t update_steering(int32_t sp, int32_t m) {
    return fuzzy_pid_update<AxisSteering>(state, sp, m);
}

static int32_t operand(uint16_t index, uint16_t &big) {
    const int16_t v = (int16_t)pgm_read_word(&BENCH_AB[index]);
    if (v != -32767 - 1) return v;
    return (int32_t)pgm_read_dword(&BENCH_BIG[big++]);
}

static uint32_t mix(uint32_t h, int32_t v) { return h * 31u + (uint32_t)v; }

template <class Axis>
static void other(uint8_t op, int32_t a, int32_t b) {
    switch (op) {
    case 'G': fuzzy_pid_set_gain_mantissas<Axis>(state, (int16_t)(a & 0xffff), (int16_t)(a >> 16),
                                                 (int16_t)(b & 0xffff), (b >> 16) != 0); break;
    case 'M': fuzzy_pid_set_manual<Axis>(state, (int16_t)a); break;
    case 'A': fuzzy_pid_set_auto<Axis>(state, a, b); break;
    case 'R': fuzzy_pid_reset<Axis>(state, a); break;
    }
}

int main() {
    uart_init();
    TCCR1A = 0;
    TCCR1B = _BV(CS10);               // Timer1 at clk/1
    cli();
    uint16_t t0 = TCNT1;
    uint16_t t1 = TCNT1;
    const uint16_t empty = t1 - t0;
    uint8_t axis = 0;
    uint8_t case_index = 0;
    uint32_t hash = 0;
    uint16_t big = 0;
    for (uint16_t k = 0; k < BENCH_STEPS; ++k) {
        const uint8_t op = pgm_read_byte(&BENCH_OPS[k]);
        const int32_t a = operand(2 * k, big);
        const int32_t b = operand(2 * k + 1, big);
        if (op == 'K') {
            if (k) { put('H'); put(' '); put_u32(case_index); put(' '); put_u32(hash); put('\n'); ++case_index; }
            axis = (uint8_t)a;
            hash = 0;
            if (axis == 0) fuzzy_pid_init<AxisForward>(state, (int16_t)-b, (int16_t)b);
            else fuzzy_pid_init<AxisSteering>(state, (int16_t)-b, (int16_t)b);
            continue;
        }
        if (op == 'U' && !state.auto_mode) {
            // manual mode returns the held output at once: not a fuzzy-PID update
            if (axis == 0) update_forward(a, b); else update_steering(a, b);
        } else if (op == 'U') {
            t0 = TCNT1;
            if (axis == 0) update_forward(a, b); else update_steering(a, b);
            t1 = TCNT1;
            put('T'); put(' '); put_u32(case_index); put(' '); put_u32((uint16_t)(t1 - t0 - empty)); put('\n');
        } else if (axis == 0) {
            other<AxisForward>(op, a, b);
        } else {
            other<AxisSteering>(op, a, b);
        }
        hash = mix(hash, state.output);
        hash = mix(hash, state.integral_q12);
        hash = mix(hash, state.gains[0]);
        hash = mix(hash, state.gains[1]);
        hash = mix(hash, state.gains[2]);
    }
    put('H'); put(' '); put_u32(case_index); put(' '); put_u32(hash); put('\n');
    put('E'); put('\n');
    while (!(UCSR0A & _BV(TXC0))) {}
    sleep_enable();
    sleep_cpu();                      // interrupts are off: simavr quits here
    return 0;
}
