// AVR cycle benchmark and replay of the drive brain (firmware_arduino/alex/
// src/drive_brain.h) on an ATmega328P in simavr. bench_data.h (made by
// tools/bench/avr_drive.py from one scenario of tests/vectors/drive_ticks.json)
// holds the scenario's settings, parameters, gains, its commands as a
// function apply_events(brain, tick), and per control tick the encoder deltas.
// Timed with Timer1 at clk/1 and its wraps (cycles.h), the empty measurement's
// cost subtracted:
//   "T cycles"   one DriveBrain::control (the tick up to its PWMs: what the sketch times)
//   "F cycles"   the DriveBrain::finish_tick after it (the pose, a GOTO's next leg)
//   "C cycles"   one DriveBrain::configure (the SET_PARAMS path, the geometry's long divisions)
//   "G cycles"   one DriveBrain::set_gains
// and "H hash" of every tick's outputs (state, PWMs, x_mm, y_mm, heading_mdeg).
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/pgmspace.h>
#include <avr/sleep.h>
#include "../../../firmware_arduino/alex/src/drive_brain.h"
#include "bench_data.h"
#include "avr_uart.h"
#include "cycles.h"

using namespace alex_uno;

static void line(char tag, uint32_t a) { put(tag); put(' '); put_u32(a); put('\n'); }
static uint32_t mix(uint32_t h, uint32_t v) { return h * 31u + v; }

static DriveBrain *brain_ptr;
__attribute__((noinline)) void control(uint32_t now, int32_t left, int32_t right) {
    brain_ptr->control(now, left, right);
}
__attribute__((noinline)) void finish_tick() { brain_ptr->finish_tick(); }

int main() {
    uart_init();
    cycles_init();
    static DriveBrain brain(bench_settings());
    brain_ptr = &brain;
    uint32_t t0 = cycles_now();
    uint32_t t1 = cycles_now();
    const uint32_t empty = t1 - t0;
    // configuration: long, so counted in 32 bits
    t0 = cycles_now();
    const bool configured = brain.configure(bench_params());
    t1 = cycles_now();
    line('C', t1 - t0 - empty);
    t0 = cycles_now();
    const bool gains_set = brain.set_gains(bench_gains());
    t1 = cycles_now();
    line('G', t1 - t0 - empty);
    uint32_t hash = configured && gains_set ? 1 : 0;
    int32_t left = 0, right = 0;
    for (uint16_t k = 0; k < N_TICKS; ++k) {
        apply_events(brain, k);
        left += (int8_t)pgm_read_byte(&LEFT_DELTA[k]);
        right += (int8_t)pgm_read_byte(&RIGHT_DELTA[k]);
        const uint32_t now = FIRST_MS + (uint32_t)k * CONTROL_PERIOD_MS;
        t0 = cycles_now();
        control(now, left, right);
        t1 = cycles_now();
        line('T', t1 - t0 - empty);
        t0 = cycles_now();
        finish_tick();
        t1 = cycles_now();
        line('F', t1 - t0 - empty);
        hash = mix(hash, brain.state);
        hash = mix(hash, (uint32_t)(int32_t)brain.left_pwm);
        hash = mix(hash, (uint32_t)(int32_t)brain.right_pwm);
        hash = mix(hash, (uint32_t)brain.x_mm());
        hash = mix(hash, (uint32_t)brain.y_mm());
        hash = mix(hash, (uint32_t)brain.heading_mdeg());
    }
    line('H', hash);
    put('E'); put('\n');
    while (!(UCSR0A & _BV(TXC0))) {}
    cli();  // simavr ends the run at a sleep that no interrupt can end
    sleep_enable();
    sleep_cpu();
    return 0;
}
