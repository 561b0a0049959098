// The cycles benchmark of `alex firmware cycles` (host/firmware/cycles.py): the
// firmware's hardware-free core on an ATmega328P, each call timed between two
// writes of a marker pin that the harness (tools/uno_sim) stamps to the cycle.
// Markers, all on port B (sbi/cbi, 2 cycles each):
//   PB0 fuzzy_pid_update   every golden update with the fuzzy layer on (3 outputs + PID)
//   PB1 pid_step           every golden update with it off (the PID step alone)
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

#include "frame.h"            // N_RESULTS, in every group
#include "bench_data.h"
#ifdef BENCH_FUZZY
#include "fuzzy_pid_uno.h"
#endif

#if !defined(BENCH_FUZZY) && !defined(BENCH_FRAME)
#error "define the section to build: BENCH_FUZZY or BENCH_FRAME"
#endif

using namespace alex_uno;

#define MARK_ON(bit) __asm__ volatile("sbi %0, %1" : : "I"(_SFR_IO_ADDR(PORTB)), "I"(bit) : "memory")
#define MARK_OFF(bit) __asm__ volatile("cbi %0, %1" : : "I"(_SFR_IO_ADDR(PORTB)), "I"(bit) : "memory")

enum { MARK_FUZZY = 0, MARK_PID = 1, MARK_FRAME = 3, MARK_EMPTY = 4 };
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
// -- fuzzy_pid_update and pid_step over tests/vectors/fuzzy_pid_uno.json ----------
// One controller, as the brain runs it: an update with the fuzzy layer on is a
// fuzzy_pid_update (3 outputs + the PID step), one with it off the PID step
// alone. Updates in manual mode return the held output at once: not timed.
static FuzzyPidUno state;

__attribute__((noinline)) static int16_t update(int32_t sp, int32_t m) {
    return fuzzy_pid_update(state, sp, m);
}

// Configuration k of FUZZY_CONFIGS: kp, ki, kd, ke, kec, 3 scales, fuzzy (Q16).
static void read_config(uint16_t k, int32_t *gains, int32_t &ke, int32_t &kec, int32_t *scales,
                        bool &fuzzy) {
    const uint32_t *row = FUZZY_CONFIGS[k];
    for (uint8_t g = 0; g < 3; ++g) gains[g] = (int32_t)pgm_read_dword(&row[g]);
    ke = (int32_t)pgm_read_dword(&row[3]);
    kec = (int32_t)pgm_read_dword(&row[4]);
    for (uint8_t g = 0; g < 3; ++g) scales[g] = (int32_t)pgm_read_dword(&row[5 + g]);
    fuzzy = pgm_read_dword(&row[8]) != 0;
}

static int32_t operand(uint16_t index, uint16_t &big) {
    const int16_t v = (int16_t)pgm_read_word(&FUZZY_AB[index]);
    if (v != -32767 - 1) return v;
    return (int32_t)pgm_read_dword(&FUZZY_BIG[big++]);
}

static void other(uint8_t op, int32_t a, int32_t b) {
    int32_t gains[3], scales[3], ke, kec;
    bool fuzzy;
    switch (op) {
    case 'K':
        read_config((uint16_t)b, gains, ke, kec, scales, fuzzy);
        fuzzy_pid_init(state, (int16_t)a, gains, ke, kec, scales, fuzzy);
        break;
    case 'F':
        read_config((uint16_t)a, gains, ke, kec, scales, fuzzy);
        fuzzy_pid_configure_q16(state, gains, ke, kec, scales, fuzzy, b != 0);
        break;
    case 'G': fuzzy_pid_set_gain_mantissas(state, (int16_t)(a & 0xffff), (int16_t)(a >> 16),
                                           (int16_t)(b & 0xffff), (b >> 16) != 0); break;
    case 'M': fuzzy_pid_set_manual(state, (int16_t)a); break;
    case 'A': fuzzy_pid_set_auto(state, a, b); break;
    case 'R': fuzzy_pid_reset(state, a); break;
    }
}

static uint32_t bench_fuzzy() {
    uint32_t hash = 0;
    uint16_t big = 0;
    for (uint16_t k = 0; k < FUZZY_STEPS; ++k) {
        const uint8_t op = pgm_read_byte(&FUZZY_OPS[k]);
        const int32_t a = operand((uint16_t)(2 * k), big);
        const int32_t b = operand((uint16_t)(2 * k + 1), big);
        if (op == 'U' && state.pid.auto_mode && state.fuzzy) {
            MARK_ON(MARK_FUZZY);
            update(a, b);
            MARK_OFF(MARK_FUZZY);
        } else if (op == 'U' && state.pid.auto_mode) {
            MARK_ON(MARK_PID);
            update(a, b);
            MARK_OFF(MARK_PID);
        } else if (op == 'U') {
            update(a, b);
        } else {
            other(op, a, b);
            if (op == 'K') continue;      // a case's start: not a step of the vectors
        }
        hash = mix(hash, (uint32_t)(int32_t)state.pid.output);
        hash = mix(hash, (uint32_t)state.pid.integral_q16);
        hash = mix(hash, (uint32_t)(int32_t)state.pid.gains[0]);
        hash = mix(hash, (uint32_t)(int32_t)state.pid.gains[1]);
        hash = mix(hash, (uint32_t)(int32_t)state.pid.gains[2]);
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
