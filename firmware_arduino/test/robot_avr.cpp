// The robot core alone on the ATmega328P, for tests/test_firmware_drive.py:
// it must build with avr-g++ -Wall -Wextra -Werror, and avr-size gives its
// flash and static RAM (the sketch's hardware layer and the UART rings come on
// top). The inputs are volatile so that nothing is optimised away.
#include <avr/eeprom.h>
#include <stdint.h>
#include "../alex/src/robot.h"

using namespace alex_uno;

struct PortSink {
    void write(const uint8_t *data, uint8_t n) {
        for (uint8_t i = 0; i < n; ++i) out = data[i];
    }
    volatile uint8_t out;
};

// storage.h on the EEPROM, as the hardware layer does it.
void storage_read(uint16_t address, uint8_t *data, uint8_t n) {
    eeprom_read_block(data, (const void *)address, n);
}
void storage_write(uint16_t address, const uint8_t *data, uint8_t n) {
    eeprom_update_block(data, (void *)address, n);
}
// identity_store.h's seed: 0, as shared/drive/robot.py's default (an id from the
// first HELLO's ms alone), so both robots draw the same id.
uint32_t identity_seed() { return 0; }

static Robot robot(0);
static PortSink sink;
volatile uint8_t rx_byte;
volatile uint32_t now_ms;
volatile int32_t left_ticks, right_ticks;
volatile int16_t pwm_out;

int main() {
    for (;;) {
        const uint8_t byte = rx_byte;
        robot.receive(&byte, 1, now_ms, sink);
        robot.tick(now_ms, left_ticks, right_ticks, 64, sink);
        pwm_out = (int16_t)(robot.left_pwm() + robot.right_pwm() + robot.state() + robot.ticked());
    }
}
