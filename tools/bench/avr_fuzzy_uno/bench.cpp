// AVR cycle benchmark and replay of the Uno fuzzy-PID path on an ATmega328P
// (simavr). bench_data.h (made by tools/bench/avr_fuzzy_uno.py from
// tests/vectors/fuzzy_pid_uno.json) holds every step of the golden cases.
// Each update is timed with Timer1 at clk/1; the empty measurement's cost is
// subtracted; updates in manual mode (which return at once) are not timed.
// Prints "T case cycles fuzzy" per timed update (fuzzy 0: the PID step alone,
// as the brain runs it with the fuzzy layer off) and "H case hash" per case
// over UART0; simavr prints the UART and quits at the final sleep.
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include "../../../firmware_arduino/alex/src/fuzzy_pid_uno.h"
#include "bench_data.h"
#include "avr_uart.h"

using namespace alex_uno;

static FuzzyPidUno state;

__attribute__((noinline)) int16_t update(int32_t sp, int32_t m) {
    return fuzzy_pid_update(state, sp, m);
}

// Config k of BENCH_CONFIGS: kp, ki, kd, ke, kec, kp_scale, ki_scale, kd_scale, fuzzy.
static void read_config(uint16_t k, int32_t *gains, int32_t &ke, int32_t &kec, int32_t *scales,
                        bool &fuzzy) {
    const uint32_t *row = BENCH_CONFIGS[k];
    for (uint8_t g = 0; g < 3; ++g) gains[g] = (int32_t)pgm_read_dword(&row[g]);
    ke = (int32_t)pgm_read_dword(&row[3]);
    kec = (int32_t)pgm_read_dword(&row[4]);
    for (uint8_t g = 0; g < 3; ++g) scales[g] = (int32_t)pgm_read_dword(&row[5 + g]);
    fuzzy = pgm_read_dword(&row[8]) != 0;
}

static int32_t operand(uint16_t index, uint16_t &big) {
    const int16_t v = (int16_t)pgm_read_word(&BENCH_AB[index]);
    if (v != -32767 - 1) return v;
    return (int32_t)pgm_read_dword(&BENCH_BIG[big++]);
}

static uint32_t mix(uint32_t h, int32_t v) { return h * 31u + (uint32_t)v; }

static void other(uint8_t op, int32_t a, int32_t b) {
    int32_t gains[3], scales[3], ke, kec;
    bool fuzzy;
    switch (op) {
    case 'G': fuzzy_pid_set_gain_mantissas(state, (int16_t)(a & 0xffff), (int16_t)(a >> 16),
                                           (int16_t)(b & 0xffff), (b >> 16) != 0); break;
    case 'F':
        read_config((uint16_t)a, gains, ke, kec, scales, fuzzy);
        fuzzy_pid_configure_q16(state, gains, ke, kec, scales, fuzzy, b != 0);
        break;
    case 'M': fuzzy_pid_set_manual(state, (int16_t)a); break;
    case 'A': fuzzy_pid_set_auto(state, a, b); break;
    case 'R': fuzzy_pid_reset(state, a); break;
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
    uint8_t case_index = 0;
    uint32_t hash = 0;
    uint16_t big = 0;
    for (uint16_t k = 0; k < BENCH_STEPS; ++k) {
        const uint8_t op = pgm_read_byte(&BENCH_OPS[k]);
        const int32_t a = operand(2 * k, big);
        const int32_t b = operand(2 * k + 1, big);
        if (op == 'K') {
            if (k) { put('H'); put(' '); put_u32(case_index); put(' '); put_u32(hash); put('\n'); ++case_index; }
            hash = 0;
            int32_t gains[3], scales[3], ke, kec;
            bool fuzzy;
            read_config((uint16_t)b, gains, ke, kec, scales, fuzzy);
            fuzzy_pid_init(state, (int16_t)a, gains, ke, kec, scales, fuzzy);
            continue;
        }
        if (op == 'U' && !state.pid.auto_mode) {
            // manual mode returns the held output at once: not a fuzzy-PID update
            update(a, b);
        } else if (op == 'U') {
            t0 = TCNT1;
            update(a, b);
            t1 = TCNT1;
            put('T'); put(' '); put_u32(case_index); put(' '); put_u32((uint16_t)(t1 - t0 - empty));
            put(' '); put(state.fuzzy ? '1' : '0'); put('\n');
        } else {
            other(op, a, b);
        }
        hash = mix(hash, state.pid.output);
        hash = mix(hash, state.pid.integral_q16);
        hash = mix(hash, state.pid.gains[0]);
        hash = mix(hash, state.pid.gains[1]);
        hash = mix(hash, state.pid.gains[2]);
    }
    put('H'); put(' '); put_u32(case_index); put(' '); put_u32(hash); put('\n');
    put('E'); put('\n');
    while (!(UCSR0A & _BV(TXC0))) {}
    sleep_enable();
    sleep_cpu();                      // interrupts are off: simavr quits here
    return 0;
}
