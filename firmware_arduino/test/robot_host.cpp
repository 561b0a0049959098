// Host driver for the robot (firmware_arduino/alex/src/robot.h over the drive
// brain and the protocol endpoint), run by tests/test_firmware_drive.py under
// the host g++ with AddressSanitizer and UBSan. One request a line on stdin,
// one answer line each; the test runs the same requests through
// shared/drive/robot.py and compares. Hex strings; "-" is the empty string.
//   P boot_ms build_id structure -> "P"                 a fresh Robot (power-on)
//   W now                        -> "W"                 power_on(now): a reset
//   X now hex                    -> "O hex"             receive
//   K now left right room        -> "K ticked state left_pwm right_pwm hex"   tick (telemetry)
//   E address value              -> "E"                 poke the EEPROM (a damaged image)
//   Q                            -> "Q state session watchdog_ms watchdog_stops skipped rate
//                                    last_rx_ms x_mm y_mm heading_mdeg settings"
//   Z seed chunks                -> "Z ..."             the fuzz run (see fuzz())
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "../alex/src/robot.h"
#include "host_io.h"

using namespace alex_uno;


// The EEPROM of storage.h on a RAM array: erased at each P, kept across W (a reset).
static uint8_t eeprom[EEPROM_BYTES];
static void erase_eeprom() { memset(eeprom, EEPROM_ERASED, sizeof eeprom); }
void storage_read(uint16_t address, uint8_t *data, uint8_t n) {
    if (address + n > EEPROM_BYTES) { printf("EEPROM READ OUT OF RANGE\n"); exit(2); }
    memcpy(data, eeprom + address, n);
}
void storage_write(uint16_t address, const uint8_t *data, uint8_t n) {
    if (address + n > EEPROM_BYTES) { printf("EEPROM WRITE OUT OF RANGE\n"); exit(2); }
    memcpy(eeprom + address, data, n);
}
// identity_store.h's seed: 0, as shared/drive/robot.py's default (an id from the
// first HELLO's ms alone), so both robots draw the same id.
uint32_t identity_seed() { return 0; }

// -- the fuzz run ------------------------------------------------------------------
// Decodes everything the robot sends: it must be valid replies and telemetry only.
struct CheckingSink {
    FrameDecoder out;
    uint32_t writes, bad_kind, nacks, telemetry, acks;
    CheckingSink() : writes(0), bad_kind(0), nacks(0), telemetry(0), acks(0) {}
    void write(const uint8_t *bytes, uint8_t count) {
        if (count > 1) ++writes;  // a frame (a lone 0x00 is the lead zero)
        for (uint8_t i = 0; i < count; ++i) {
            if (out.feed_byte(bytes[i]) != RESULT_FRAME) continue;
            if (out.kind == KIND_COMMAND) ++bad_kind;
            if (out.msg_id == ID_NACK) ++nacks;
            if (out.msg_id == ID_ACK) ++acks;
            if (out.msg_id == ID_TELEMETRY) ++telemetry;
        }
    }
};

// A command frame with random, mostly in-range fields: a valid HELLO first and
// then often, so that motions really run.
static uint8_t random_command(uint8_t *chunk, uint16_t session) {
    uint8_t payload[MAX_PAYLOAD_BYTES];
    uint8_t id = (uint8_t)(1 + rnd() % MAX_COMMAND_ID);
    const uint8_t size = payload_size(id);
    for (uint8_t i = 0; i < size; ++i) payload[i] = (uint8_t)rnd();
    switch (id) {  // bring most fields into range
    case ID_HELLO: case ID_HEARTBEAT:
        put_le16(payload, rnd() % 4 ? session : (uint16_t)rnd());
        if (id == ID_HEARTBEAT) put_le16(payload + 2, (uint16_t)(rnd() % 3000));
        break;
    case ID_DRIVE_OPEN_LOOP:
        put_le16(payload, (uint16_t)(int16_t)((int32_t)(rnd() % 511) - 255));
        put_le16(payload + 2, (uint16_t)(int16_t)((int32_t)(rnd() % 511) - 255));
        put_le16(payload + 4, (uint16_t)(rnd() % 3000));
        break;
    case ID_MOVE:
        put_le16(payload, (uint16_t)(int16_t)((int32_t)(rnd() % 2001) - 1000));
        put_le16(payload + 2, (uint16_t)(10 + rnd() % 500));
        break;
    case ID_TURN:
        put_le16(payload, (uint16_t)(int16_t)((int32_t)(rnd() % 721) - 360));
        put_le16(payload + 2, (uint16_t)(5 + rnd() % 400));
        break;
    case ID_GOTO_SETPOINT:
        payload[0] = (uint8_t)(rnd() % 9);
        put_le16(payload + 1, (uint16_t)(10 + rnd() % 500));
        break;
    case ID_SET_GAINS:
        for (uint8_t i = 0; i < 6; ++i) put_le32(payload + 4 * i, rnd() % (40u << 16));
        payload[24] = (uint8_t)(rnd() % 2);
        for (uint8_t i = 0; i < 5; ++i) put_le32(payload + 25 + 4 * i, rnd() % (4u << 16));
        break;
    case ID_SET_PARAMS:
        put_le32(payload, 10000 + rnd() % 490001);
        put_le32(payload + 4, 20000 + rnd() % 980001);
        put_le16(payload + 8, (uint16_t)(1 + rnd() % 2000));
        put_le16(payload + 10, (uint16_t)(1 + rnd() % 200));
        payload[12] = (uint8_t)(rnd() % 80);
        break;
    case ID_SET_TELEMETRY:
        put_le16(payload, (uint16_t)(rnd() % 120));
        break;
    default:
        break;
    }
    return encode_frame(chunk, KIND_COMMAND, (uint8_t)rnd(), id, payload, size, PROTOCOL_VERSION,
                        rnd() % 2 == 0);
}

static void fuzz(uint32_t seed, uint32_t chunks) {
    rng_state = seed ? seed : 1;
    erase_eeprom();
    Robot *robot = new Robot(0);  // host test only: the core itself allocates nothing
    CheckingSink sink;
    static uint8_t chunk[256];
    uint32_t now = 0, total = 0, ticks = 0, bad_output = 0, motions = 0, states_seen = 0;
    int32_t left = 0, right = 0;
    uint16_t session = 1;
    for (uint32_t c = 0; c < chunks; ++c) {
        unsigned n = 0;
        const uint32_t r = rnd();
        const uint8_t how = (uint8_t)(r % 10);
        if (how <= 1) {  // random bytes, zeros rarer or frequent
            n = (r >> 8) % 90;
            const uint8_t zero_odds = how == 0 ? 4 : 64;
            for (unsigned i = 0; i < n; ++i) {
                const uint32_t b = rnd();
                chunk[i] = (b % zero_odds == 0) ? 0 : (uint8_t)(b >> 8);
            }
        } else if (how <= 6) {  // a command, sometimes mutated
            if (rnd() % 50 == 0) session = (uint16_t)(1 + rnd() % 3);
            n = random_command(chunk, session);
            if (how == 6 && n) {
                const unsigned at = rnd() % n;
                chunk[at] ^= (uint8_t)(1u << (rnd() % 8));
            }
        } else if (how == 7 && rnd() % 200 == 0) {
            robot->power_on(now);  // a reset
        }
        robot->receive(chunk, (uint16_t)n, now, sink);
        total += n;
        // Time and wheels move on: wheels follow the PWM roughly, one sometimes held.
        const uint32_t steps = 1 + rnd() % 30;
        for (uint32_t s = 0; s < steps; ++s) {
            ++now;
            const bool hold = (c >> 12) % 5 == 0;
            if (robot->left_pwm() > 40 || robot->left_pwm() < -40) left += robot->left_pwm() > 0 ? 1 : -1;
            if (!hold && (robot->right_pwm() > 40 || robot->right_pwm() < -40))
                right += robot->right_pwm() > 0 ? 1 : -1;
            if (rnd() % 500 == 0) left += (int32_t)(rnd() % 2001) - 1000;  // an encoder glitch
            robot->tick(now, left, right, (uint8_t)(rnd() % 4 ? 64 : rnd() % 64), sink);
            if (robot->ticked()) ++ticks;
            const int16_t lp = robot->left_pwm(), rp = robot->right_pwm();
            if (lp < -PWM_MAX || lp > PWM_MAX || rp < -PWM_MAX || rp > PWM_MAX || robot->state() > 5)
                ++bad_output;
            if (robot->state() == STATE_MOVING || robot->state() == STATE_TURNING) ++motions;
            states_seen |= 1u << robot->state();
        }
    }
    const bool ok = bad_output == 0 && sink.out.rejects() == 0 && sink.out.frames() == sink.writes
                    && sink.bad_kind == 0;
    printf("Z %s chunks %u bytes %u ticks %u frames_out %u acks %u nacks %u telemetry %u "
           "motion_ticks %u states 0x%02x skipped %u\n",
           ok ? "OK" : "FAIL", chunks, total, ticks, sink.writes, sink.acks, sink.nacks,
           sink.telemetry, motions, states_seen, robot->telemetry_skipped);
    delete robot;
}

static void status_line(const Robot &robot) {
    printf("Q %u %u %u %u %u %u %u %" PRId32 " %" PRId32 " %" PRId32 " %u\n", robot.state(),
           robot.session_id, robot.watchdog_ms, robot.watchdog_stops, robot.telemetry_skipped,
           robot.telemetry_rate_hz, robot.endpoint.last_rx_ms, robot.brain.x_mm(),
           robot.brain.y_mm(), robot.brain.heading_mdeg(), robot.settings);
}

int main() {
    static char line[4 * MAX_BYTES];
    static uint8_t a[MAX_BYTES];
    erase_eeprom();
    Robot *robot = new Robot(0);
    while (fgets(line, sizeof line, stdin)) {
        const char op = line[0];
        if (op == 'P') {
            delete robot;
            erase_eeprom();
            DriveSettings settings = default_settings();
            settings.loop_structure = (uint8_t)atoi(field(line, 3));
            robot = new Robot((uint32_t)strtoul(field(line, 1), 0, 10), settings);
            robot->build_id = (uint32_t)strtoul(field(line, 2), 0, 10);
            printf("P\n");
        } else if (op == 'W') {
            robot->power_on((uint32_t)strtoul(field(line, 1), 0, 10));
            printf("W\n");
        } else if (op == 'X') {
            BufferSink sink;
            const uint32_t now = (uint32_t)strtoul(field(line, 1), 0, 10);
            const int n = unhex(field(line, 2), a);
            robot->receive(a, (uint16_t)n, now, sink);
            printf("O ");
            print_hex(sink.data, sink.n);
            printf("\n");
        } else if (op == 'K') {
            BufferSink sink;
            const uint32_t now = (uint32_t)strtoul(field(line, 1), 0, 10);
            const int32_t left = (int32_t)strtol(field(line, 2), 0, 10);
            const int32_t right = (int32_t)strtol(field(line, 3), 0, 10);
            const uint8_t room = (uint8_t)atoi(field(line, 4));
            robot->tick(now, left, right, room, sink);
            printf("K %d %u %d %d ", robot->ticked() ? 1 : 0, robot->state(), robot->left_pwm(),
                   robot->right_pwm());
            print_hex(sink.data, sink.n);
            printf("\n");
        } else if (op == 'E') {
            eeprom[strtoul(field(line, 1), 0, 10) % EEPROM_BYTES] = (uint8_t)atoi(field(line, 2));
            printf("E\n");
        } else if (op == 'Q') {
            status_line(*robot);
        } else if (op == 'Z') {
            fuzz((uint32_t)strtoul(field(line, 1), 0, 10), (uint32_t)strtoul(field(line, 2), 0, 10));
        } else {
            printf("? %s", line);
        }
        fflush(stdout);
    }
    delete robot;
    return 0;
}
