// The whole robot (firmware_arduino/alex/src/robot.h: endpoint, brain,
// controllers, settings store) on an ATmega328P in simavr, for
// tools/bench/avr_drive.py: robot_data.h holds a session of command frames
// (HELLO, HEARTBEAT, SET_TELEMETRY, SET_GAINS with fuzzy on, SET_PARAMS,
// GET_GAINS, GET_STATUS, MOVE, GOTO_SETPOINT, DRIVE_OPEN_LOOP, STOP, TURN,
// SAVE, a bad CRC, ...) and when to send each; at RESET_MS the board resets
// and boots from the saved image. The stack is painted before anything runs; after the session the
// deepest unpainted byte gives the stack's high-water mark. Prints
//   "S bytes"          the stack's high-water mark (from RAMEND down)
//   "K cycles"         one Robot::tick that ran the brain (a control tick)
//   "R cycles"         one Robot::receive of a whole command frame (its reply included)
//   "O hash"           of every byte the robot sent (replies and telemetry)
#include <avr/eeprom.h>
#include <avr/io.h>
#include <avr/pgmspace.h>
#include <avr/sleep.h>
#include "../../../firmware_arduino/alex/src/robot.h"
#include "robot_data.h"
#include "avr_uart.h"
#include "cycles.h"

using namespace alex_uno;

void storage_read(uint16_t address, uint8_t *data, uint8_t n) {
    eeprom_read_block(data, (const void *)address, n);
}
void storage_write(uint16_t address, const uint8_t *data, uint8_t n) {
    eeprom_update_block(data, (void *)address, n);
}
// identity_store.h's seed: 0, as shared/drive/robot.py's default (an id from the
// first HELLO's ms alone), so both robots draw the same id.
uint32_t identity_seed() { return 0; }

extern uint8_t __heap_start;  // the end of .data and .bss (no heap is used)
static const uint8_t PAINT = 0xA5;

// Runs at .init3 (the stack pointer and r1 are set up, the C++ constructors,
// among them the Robot's power_on, not run yet): paints from the end of .bss
// to just below the stack pointer.
__attribute__((naked, used, section(".init3"))) void paint_stack() {
    for (uint8_t *p = &__heap_start; p < (uint8_t *)SP - 8; ++p) *p = PAINT;
}

static void line(char tag, uint32_t a) { put(tag); put(' '); put_u32(a); put('\n'); }
static uint32_t mix(uint32_t h, uint32_t v) { return h * 31u + v; }

struct HashSink {
    uint32_t hash = 0;
    void write(const uint8_t *data, uint8_t n) {
        for (uint8_t i = 0; i < n; ++i) hash = mix(hash, data[i]);
    }
};

static Robot robot(0);
static HashSink sink;

__attribute__((noinline)) void robot_tick(uint32_t now, int32_t l, int32_t r) {
    robot.tick(now, l, r, 64, sink);
}
__attribute__((noinline)) void robot_receive(const uint8_t *data, uint8_t n, uint32_t now) {
    robot.receive(data, n, now, sink);
}

int main() {
    uart_init();
    cycles_init();
    uint32_t t0 = cycles_now(), t1 = cycles_now();
    const uint32_t empty = t1 - t0;
    int32_t left = 0, right = 0;
    uint16_t next = 0, start = 0;
    uint8_t frame[MAX_FRAME_BYTES + 1];
    for (uint32_t now = 0; now < SESSION_MS; ++now) {
        if (now == RESET_MS) robot.power_on(now);  // a reset: the EEPROM keeps what SAVE wrote
        while (next < N_SENDS && pgm_read_word(&SEND_AT_MS[next]) == now) {
            const uint8_t n = pgm_read_byte(&SEND_LENGTH[next]);
            for (uint8_t i = 0; i < n; ++i) frame[i] = pgm_read_byte(&SEND_BYTES[start + i]);
            start = (uint16_t)(start + n);
            t0 = cycles_now();
            robot_receive(frame, n, now);
            t1 = cycles_now();
            line('R', t1 - t0 - empty);
            ++next;
        }
        // wheels that follow the PWM: a tick a millisecond beyond the deadband
        if (robot.left_pwm() > 40 || robot.left_pwm() < -40) left += robot.left_pwm() > 0 ? 1 : -1;
        if (robot.right_pwm() > 40 || robot.right_pwm() < -40) right += robot.right_pwm() > 0 ? 1 : -1;
        t0 = cycles_now();
        robot_tick(now, left, right);
        t1 = cycles_now();
        if (robot.ticked()) line('K', t1 - t0 - empty);
    }
    uint8_t *p = &__heap_start;
    while (p <= (uint8_t *)RAMEND && *p == PAINT) ++p;
    line('S', (uint32_t)((uint8_t *)RAMEND - p + 1));
    line('O', sink.hash);
    put('E'); put('\n');
    while (!(UCSR0A & _BV(TXC0))) {}
    cli();  // simavr ends the run at a sleep that no interrupt can end
    sleep_enable();
    sleep_cpu();
    return 0;
}
