// The cycles benchmark of `alex firmware cycles` (host/firmware/cycles.py): the
// firmware's hardware-free core on an ATmega328P, each call timed between two
// writes of a marker pin that the harness (tools/uno_sim) stamps to the cycle.
// Markers, all on port B (sbi/cbi, 2 cycles each):
//   PB0 fuzzy_pid_update   every golden update with the fuzzy layer on (3 outputs + PID)
//   PB1 pid_step           every golden update with it off (the PID step alone)
//   PB2 tick               every Robot::tick call (one a millisecond, as the sketch makes)
//   PB5 control            raised before PB2 falls when that call ran the brain: a
//                          control tick (both wheels + the brain), as hal/markers.h does
//   PB3 frame_decode       FrameDecoder::feed_byte, per byte of the golden frames
//                          and decoder streams
//   PB4 empty              sbi then cbi: the markers' own cost, which the host subtracts
// The outputs are hashed as the golden vectors say they must come out, and the
// hashes left in RAM (bench_*) for the host to check; then the AVR sleeps with
// interrupts off, which ends the run. bench_data.h is made from tests/vectors/
// by bench_data.py.
// Together the sections overflow the 32 KB flash, so the Makefile builds one
// ELF per group: -DBENCH_FUZZY (fuzzy_pid_update, pid_step), -DBENCH_FRAME,
// -DBENCH_TICK.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/pgmspace.h>
#include <avr/sleep.h>

#include "frame.h"            // N_RESULTS, in every group
#include "bench_data.h"
#ifdef BENCH_FUZZY
#include "fuzzy_pid_uno.h"
#endif
// The tick group's diagnostic build (make bench-trace): it also writes, over
// UART0, what each step gave, so the host can find the first step that
// differs from shared/'s Robot. Its timings include that output: not used.
#ifdef BENCH_TICK_TRACE
#define BENCH_TICK
#endif
#ifdef BENCH_TICK
#include <avr/eeprom.h>
#include "robot.h"
#endif

#if !defined(BENCH_FUZZY) && !defined(BENCH_FRAME) && !defined(BENCH_TICK)
#error "define the section to build: BENCH_FUZZY, BENCH_FRAME or BENCH_TICK"
#endif

using namespace alex_uno;

#define MARK_ON(bit) __asm__ volatile("sbi %0, %1" : : "I"(_SFR_IO_ADDR(PORTB)), "I"(bit) : "memory")
#define MARK_OFF(bit) __asm__ volatile("cbi %0, %1" : : "I"(_SFR_IO_ADDR(PORTB)), "I"(bit) : "memory")

enum { MARK_FUZZY = 0, MARK_PID = 1, MARK_TICK = 2, MARK_FRAME = 3, MARK_EMPTY = 4, MARK_CONTROL = 5 };
enum { SECTION_FUZZY = 1, SECTION_TICK = 4, SECTION_FRAME = 8 };

extern "C" {
volatile uint32_t bench_fuzzy_hash;
volatile uint32_t bench_frame_hash;
volatile uint32_t bench_tick_hash;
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

#ifdef BENCH_TICK
// -- control_tick: the Robot over the golden drive scenarios -----------------------
// What the robot sends is copied during the call and hashed after it, so the
// hash is not in the timed window.
struct CopySink {
    uint8_t data[2 * MAX_FRAME_BYTES + 2];
    uint8_t n;
    void write(const uint8_t *bytes, uint8_t count) {
        for (uint8_t i = 0; i < count && n < sizeof data; ++i) data[n++] = bytes[i];
    }
};

// storage.h on the EEPROM, as the hardware layer does it (simavr's starts
// erased, as shared/'s Robot's blank storage: both boot on the defaults).
void storage_read(uint16_t address, uint8_t *data, uint8_t n) {
    eeprom_read_block(data, (const void *)address, n);
}
void storage_write(uint16_t address, const uint8_t *data, uint8_t n) {
    eeprom_update_block(data, (void *)address, n);
}
// identity_store.h's seed: 0, as shared/drive/robot.py's default, so both
// robots draw the same id (the bench compares their replies byte for byte).
uint32_t identity_seed() { return 0; }

static Robot robot(0);
static CopySink sink;

__attribute__((noinline)) static void tick(uint32_t now_ms, int32_t left, int32_t right) {
    robot.tick(now_ms, left, right, TICK_ROOM, sink);
}

#ifdef BENCH_TICK_TRACE
static void trace(uint8_t c) {
    while (!(UCSR0A & _BV(UDRE0))) {}
    UDR0 = c;
}
#else
static void trace(uint8_t) {}
#endif

// Per step, the trace holds: 0xEE, n, the n bytes sent; after a tick also
// 0xDD, left PWM, right PWM (low bytes), state, ticked.
static uint32_t drain(uint32_t hash) {
    trace(0xEE);
    trace(sink.n);
    for (uint8_t i = 0; i < sink.n; ++i) trace(sink.data[i]);
    for (uint8_t i = 0; i < sink.n; ++i) hash = mix(hash, sink.data[i]);
    sink.n = 0;
    return hash;
}

// The script comes over UART0 at 1 Mbaud (UBRR0 1, U2X: exact at 16 MHz),
// from the host (bench_data.py's tick_stream), read by polling.
static uint8_t get() {
    while (!(UCSR0A & _BV(RXC0))) {}
    return UDR0;
}

static uint16_t get16() {
    const uint8_t lo = get();
    return (uint16_t)(lo | ((uint16_t)get() << 8));
}

static inline __attribute__((always_inline)) uint32_t bench_tick() {
    UCSR0A = _BV(U2X0);
    UBRR0H = 0;
    UBRR0L = 1;
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
#ifdef BENCH_TICK_TRACE
    UCSR0B = _BV(RXEN0) | _BV(TXEN0);
#else
    UCSR0B = _BV(RXEN0);
#endif
    uint32_t hash = 0;
    uint8_t frame[MAX_FRAME_BYTES + 1];
    uint32_t now_ms = 0;
    int32_t left = 0, right = 0;
    for (;;) {
        const uint8_t op = get();
        if (op == 'E') break;
        if (op == 'N') now_ms += 1;       // the next millisecond, the same counts
        else now_ms = get16();
        if (op == 'P') {
            robot.power_on(now_ms);
        } else if (op == 'B') {
            const uint8_t n = get();
            for (uint8_t i = 0; i < n; ++i) {
                const uint8_t byte = get();
                if (i < sizeof frame) frame[i] = byte;
            }
            robot.receive(frame, n < sizeof frame ? n : sizeof frame, now_ms, sink);
            hash = drain(hash);
        } else {
            if (op == 'T') {
                left = (int16_t)get16();
                right = (int16_t)get16();
            }
            MARK_OFF(MARK_CONTROL);
            MARK_ON(MARK_TICK);
            tick(now_ms, left, right);
            if (robot.ticked()) MARK_ON(MARK_CONTROL);
            MARK_OFF(MARK_TICK);
            hash = drain(hash);
            hash = mix(hash, (uint32_t)(int32_t)robot.left_pwm());
            hash = mix(hash, (uint32_t)(int32_t)robot.right_pwm());
            hash = mix(hash, robot.state());
            hash = mix(hash, robot.ticked() ? 1u : 0u);
            trace(0xDD);
            trace((uint8_t)robot.left_pwm());
            trace((uint8_t)robot.right_pwm());
            trace(robot.state());
            trace(robot.ticked() ? 1 : 0);
        }
    }
    return hash;
}
#endif

int main() {
    DDRB = 0x3F;
    cli();
    for (uint8_t i = 0; i < 16; ++i) {
        MARK_ON(MARK_EMPTY);
        MARK_OFF(MARK_EMPTY);
    }
#ifdef BENCH_FUZZY
    bench_fuzzy_hash = bench_fuzzy();
    bench_sections |= SECTION_FUZZY;
#endif
#ifdef BENCH_TICK
    bench_tick_hash = bench_tick();
    bench_sections |= SECTION_TICK;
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
