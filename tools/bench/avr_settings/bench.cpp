// AVR cycle benchmark and replay of the settings store (firmware_arduino/alex/
// src/settings_store.h) on an ATmega328P in simavr, storage.h implemented over
// avr-libc's <avr/eeprom.h> as the hardware layer will. bench_data.h (made by
// tools/bench/avr_settings.py from shared/drive/settings_image.py) holds
// images (valid ones and one or more failing each check) and payload pairs.
// Timed with Timer1 at clk/1, the empty measurement's cost subtracted:
//   "C check cycles"  settings_decode of an image in RAM
//   "L check cycles"  settings_load of the same image placed in the EEPROM
//                     (its reads included: 4 cycles a byte of CPU halt)
//   "E check cycles"  settings_encode of a payload pair into RAM
//   "S check cycles"  settings_save of it (simavr completes EEPROM writes at
//                     once: these are CPU cycles, not the 3.3 ms a byte of the part)
// and hashes: "H" of the decoded payloads, "W" of the encoded images, "V" of
// the EEPROM's two slots after each save. simavr quits at the final sleep.
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/eeprom.h>
#include <avr/sleep.h>
#include "../../../firmware_arduino/alex/src/settings_store.h"
#include "bench_data.h"
#include "avr_uart.h"

using namespace alex_uno;

void storage_read(uint16_t address, uint8_t *data, uint8_t n) {
    eeprom_read_block(data, (const void *)address, n);
}
void storage_write(uint16_t address, const uint8_t *data, uint8_t n) {
    eeprom_update_block(data, (void *)address, n);
}

static void line2(char tag, uint32_t a, uint32_t b) {
    put(tag); put(' '); put_u32(a); put(' '); put_u32(b); put('\n');
}
static uint32_t mix(uint32_t h, uint32_t v) { return h * 31u + v; }

__attribute__((noinline)) uint8_t decode(const uint8_t *image, uint8_t *g, uint8_t *p) {
    return settings_decode(image, g, p);
}
__attribute__((noinline)) uint8_t load(uint8_t *g, uint8_t *p) { return settings_load(g, p); }
__attribute__((noinline)) uint8_t encode(const uint8_t *g, const uint8_t *p, uint8_t *image) {
    return settings_encode(g, p, image);
}
__attribute__((noinline)) uint8_t save(const uint8_t *g, const uint8_t *p) {
    return settings_save(g, p);
}

int main() {
    uart_init();
    TCCR1A = 0;
    TCCR1B = _BV(CS10);
    cli();
    uint16_t t0 = TCNT1;
    uint16_t t1 = TCNT1;
    const uint16_t empty = t1 - t0;
    uint8_t image[IMAGE_BYTES], gains[SIZE_SET_GAINS], params[SIZE_SET_PARAMS];
    uint32_t decoded = 0;
    for (uint8_t k = 0; k < N_IMAGES; ++k) {
        for (uint8_t i = 0; i < IMAGE_BYTES; ++i) image[i] = pgm_read_byte(&IMAGES[k][i]);
        t0 = TCNT1;
        uint8_t check = decode(image, gains, params);
        t1 = TCNT1;
        line2('C', check, (uint16_t)(t1 - t0 - empty));
        if (check == IMAGE_OK) {
            for (uint8_t i = 0; i < SIZE_SET_GAINS; ++i) decoded = mix(decoded, gains[i]);
            for (uint8_t i = 0; i < SIZE_SET_PARAMS; ++i) decoded = mix(decoded, params[i]);
        }
        eeprom_write_block(image, (void *)IMAGE_ADDRESS, IMAGE_BYTES);
        t0 = TCNT1;
        check = load(gains, params);
        t1 = TCNT1;
        line2('L', check, (uint16_t)(t1 - t0 - empty));
    }
    put('H'); put(' '); put_u32(decoded); put('\n');
    uint32_t encoded = 0, stored = 0;
    for (uint8_t k = 0; k < N_PAIRS; ++k) {
        for (uint8_t i = 0; i < SIZE_SET_GAINS; ++i) gains[i] = pgm_read_byte(&PAIRS[k][i]);
        for (uint8_t i = 0; i < SIZE_SET_PARAMS; ++i) params[i] = pgm_read_byte(&PAIRS[k][SIZE_SET_GAINS + i]);
        t0 = TCNT1;
        uint8_t check = encode(gains, params, image);
        t1 = TCNT1;
        line2('E', check, (uint16_t)(t1 - t0 - empty));
        if (check == IMAGE_OK) {
            for (uint8_t i = 0; i < IMAGE_BYTES; ++i) encoded = mix(encoded, image[i]);
        }
        t0 = TCNT1;
        check = save(gains, params);
        t1 = TCNT1;
        line2('S', check, (uint16_t)(t1 - t0 - empty));
        for (uint8_t i = 0; i < 2 * SLOT_BYTES; ++i) {
            stored = mix(stored, eeprom_read_byte((const uint8_t *)(SLOT_0_ADDRESS + i)));
        }
    }
    put('W'); put(' '); put_u32(encoded); put('\n');
    put('V'); put(' '); put_u32(stored); put('\n');
    put('Z'); put('\n');
    while (!(UCSR0A & _BV(TXC0))) {}
    sleep_enable();
    sleep_cpu();
    return 0;
}
