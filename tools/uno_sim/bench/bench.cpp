// The cycles benchmark of `alex firmware cycles` (host/firmware/cycles.py): the
// firmware's hardware-free core on an ATmega328P, each call timed between two
// writes of a marker pin that the harness (tools/uno_sim) stamps to the cycle.
// Markers, all on port B (sbi/cbi, 2 cycles each):
//   PB0 fuzzy_pid_update   every golden update in auto mode (3 outputs + PID)
//   PB3 frame_decode       FrameDecoder::feed_byte, per byte of the golden frames
//                          and decoder streams
//   PB4 empty              sbi then cbi: the markers' own cost, which the host subtracts
// The outputs are hashed as the golden vectors say they must come out, and the
// hashes left in RAM (bench_*) for the host to check; then the AVR sleeps with
// interrupts off, which ends the run. bench_data.h is made from tests/vectors/
// by bench_data.py.
// Together the sections overflow the 32 KB flash, so the Makefile builds one
// ELF per group: -DBENCH_FUZZY (fuzzy_pid_update, pid_step), -DBENCH_FRAME.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/pgmspace.h>
#include <avr/sleep.h>

#include "frame.h"
#include "fuzzy_pid_uno.h"
#include "bench_data.h"

#if !defined(BENCH_FUZZY) && !defined(BENCH_FRAME)
#error "define the section to build: BENCH_FUZZY or BENCH_FRAME"
#endif

using namespace alex_uno;

#define MARK_ON(bit) __asm__ volatile("sbi %0, %1" : : "I"(_SFR_IO_ADDR(PORTB)), "I"(bit) : "memory")
#define MARK_OFF(bit) __asm__ volatile("cbi %0, %1" : : "I"(_SFR_IO_ADDR(PORTB)), "I"(bit) : "memory")

enum { MARK_FUZZY = 0, MARK_FRAME = 3, MARK_EMPTY = 4 };
enum { SECTION_FUZZY = 1, SECTION_FRAME = 8 };

extern "C" {
volatile uint32_t bench_fuzzy_hash;
volatile uint32_t bench_frame_hash;
volatile uint32_t bench_frame_counts[N_RESULTS];
volatile uint8_t bench_sections;     // the SECTION_ bits that ran
volatile uint8_t bench_done;
}

static uint32_t mix(uint32_t h, uint32_t v) { return h * 31u + v; }

#ifdef BENCH_FUZZY
// -- fuzzy_pid_update over tests/vectors/fuzzy_pid_uno.json ----------------------
static FuzzyPidUnoState state;

__attribute__((noinline)) static int16_t update_forward(int32_t sp, int32_t m) {
    return fuzzy_pid_update<AxisForward>(state, sp, m);
}
__attribute__((noinline)) static int16_t update_steering(int32_t sp, int32_t m) {
    return fuzzy_pid_update<AxisSteering>(state, sp, m);
}

static int32_t operand(uint16_t index, uint16_t &big) {
    const int16_t v = (int16_t)pgm_read_word(&FUZZY_AB[index]);
    if (v != -32767 - 1) return v;
    return (int32_t)pgm_read_dword(&FUZZY_BIG[big++]);
}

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

static uint32_t bench_fuzzy() {
    uint8_t axis = 0;
    uint32_t hash = 0;
    uint16_t big = 0;
    for (uint16_t k = 0; k < FUZZY_STEPS; ++k) {
        const uint8_t op = pgm_read_byte(&FUZZY_OPS[k]);
        const int32_t a = operand((uint16_t)(2 * k), big);
        const int32_t b = operand((uint16_t)(2 * k + 1), big);
        if (op == 'K') {
            axis = (uint8_t)a;
            if (axis == 0) fuzzy_pid_init<AxisForward>(state, (int16_t)-b, (int16_t)b);
            else fuzzy_pid_init<AxisSteering>(state, (int16_t)-b, (int16_t)b);
            continue;
        }
        if (op == 'U' && state.auto_mode) {
            MARK_ON(MARK_FUZZY);
            if (axis == 0) update_forward(a, b); else update_steering(a, b);
            MARK_OFF(MARK_FUZZY);
        } else if (op == 'U') {
            // manual mode returns the held output at once: not a fuzzy-PID update
            if (axis == 0) update_forward(a, b); else update_steering(a, b);
        } else if (axis == 0) {
            other<AxisForward>(op, a, b);
        } else {
            other<AxisSteering>(op, a, b);
        }
        hash = mix(hash, (uint32_t)(int32_t)state.output);
        hash = mix(hash, (uint32_t)state.integral_q12);
        hash = mix(hash, (uint32_t)(int32_t)state.gains[0]);
        hash = mix(hash, (uint32_t)(int32_t)state.gains[1]);
        hash = mix(hash, (uint32_t)(int32_t)state.gains[2]);
    }
    return hash;
}
#endif

#ifdef BENCH_FRAME
// -- frame_decode over the golden frames and decoder streams -----------------------
static FrameDecoder decoder;

__attribute__((noinline)) static uint8_t feed(uint8_t byte) { return decoder.feed_byte(byte); }

static uint32_t bench_frame() {
    uint32_t hash = 0;
    for (uint16_t k = 0; k < STREAM_BYTES; ++k) {
        const uint8_t byte = pgm_read_byte(&STREAM[k]);
        MARK_ON(MARK_FRAME);
        const uint8_t result = feed(byte);
        MARK_OFF(MARK_FRAME);
        if (result == RESULT_FRAME) {
            hash = mix(hash, decoder.kind);
            hash = mix(hash, decoder.seq);
            hash = mix(hash, decoder.msg_id);
            hash = mix(hash, decoder.version);
            hash = mix(hash, decoder.payload_length);
            for (uint8_t i = 0; i < decoder.payload_length; ++i) hash = mix(hash, decoder.payload()[i]);
        }
    }
    for (uint8_t i = 0; i < N_RESULTS; ++i) bench_frame_counts[i] = decoder.counts[i];
    return hash;
}
#endif

int main() {
    DDRB = 0x1F;
    cli();
    for (uint8_t i = 0; i < 16; ++i) {
        MARK_ON(MARK_EMPTY);
        MARK_OFF(MARK_EMPTY);
    }
#ifdef BENCH_FUZZY
    bench_fuzzy_hash = bench_fuzzy();
    bench_sections |= SECTION_FUZZY;
#endif
#ifdef BENCH_FRAME
    bench_frame_hash = bench_frame();
    bench_sections |= SECTION_FRAME;
#endif
    bench_done = 1;
    sleep_enable();
    sleep_cpu();                      // interrupts are off: the harness reports "sleeping"
    return 0;
}
