// Host driver for settings_store.h, run by tests/test_firmware_settings.py
// under the host g++ with AddressSanitizer and UBSan. storage.h is
// implemented over a 1024-byte array that stands for the Uno's EEPROM; an
// access outside it ends the run. One request a line on stdin, one answer a
// line; hex strings, "-" for none.
//   E gains_hex params_hex  -> "E check image save_check eeprom_image writes clean"
//        settings_encode into RAM, then settings_save into an erased EEPROM:
//        its image bytes, how many storage_write calls, and whether every
//        byte outside the image is still erased (1) or not (0)
//   D image_hex             -> "D check gains params load_check gains params"
//        settings_decode of the image, then settings_load of the same image
//        placed in the EEPROM; the payload buffers start as 0xA5 bytes, so an
//        untouched buffer shows as a5a5...
//   S check applied         -> "S status"   settings_status
//   W slots_hex gains_hex params_hex
//                           -> "W check slot generation save_check writes slots_hex"
//        the two slots (2 * SLOT_BYTES from SLOT_0_ADDRESS, the rest erased):
//        settings_find's result (slot 255: none), then settings_save of the
//        payloads: its result, its storage_write calls, and the slots after it
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "../alex/src/settings_store.h"

using namespace alex_uno;

static uint8_t eeprom[EEPROM_BYTES];
static unsigned writes;

static void bounds(uint16_t address, uint8_t n) {
    if ((unsigned)address + n > EEPROM_BYTES) {
        printf("EEPROM ACCESS OUT OF BOUNDS %u+%u\n", (unsigned)address, (unsigned)n);
        exit(2);
    }
}

void storage_read(uint16_t address, uint8_t *data, uint8_t n) {
    bounds(address, n);
    memcpy(data, eeprom + address, n);
}

void storage_write(uint16_t address, const uint8_t *data, uint8_t n) {
    bounds(address, n);
    memcpy(eeprom + address, data, n);
    ++writes;
}

static int unhex(const char *text, uint8_t *out, int limit) {
    if (text[0] == '-') return 0;
    int n = 0;
    while (text[0] && text[1] && text[0] != ' ' && text[0] != '\n') {
        unsigned v;
        if (n == limit || sscanf(text, "%2x", &v) != 1) return -1;
        out[n++] = (uint8_t)v;
        text += 2;
    }
    return n;
}

static void print_hex(const uint8_t *data, unsigned n) {
    if (!n) { printf("-"); return; }
    for (unsigned i = 0; i < n; ++i) printf("%02x", data[i]);
}

static const char *word(const char *line, int index) {
    const char *p = line;
    for (int i = 0; i < index; ++i) {
        p = strchr(p, ' ');
        if (!p) return "";
        ++p;
    }
    return p;
}

static void erase() {
    memset(eeprom, EEPROM_ERASED, sizeof eeprom);
    writes = 0;
}

static bool outside_erased() {
    for (unsigned i = 0; i < EEPROM_BYTES; ++i) {
        if ((i < IMAGE_ADDRESS || i >= (unsigned)IMAGE_ADDRESS + SLOT_BYTES)
            && eeprom[i] != EEPROM_ERASED) {
            return false;
        }
    }
    return true;
}

static void bad_request(const char *line) {
    printf("BAD REQUEST %s", line);
    exit(2);
}

int main() {
    static char line[4096];
    while (fgets(line, sizeof line, stdin)) {
        if (line[0] == 'E') {
            uint8_t gains[SIZE_SET_GAINS], params[SIZE_SET_PARAMS], image[IMAGE_BYTES];
            if (unhex(word(line, 1), gains, SIZE_SET_GAINS) != SIZE_SET_GAINS
                || unhex(word(line, 2), params, SIZE_SET_PARAMS) != SIZE_SET_PARAMS) {
                bad_request(line);
            }
            const uint8_t check = settings_encode(gains, params, image);
            printf("E %u ", check);
            print_hex(image, check == IMAGE_OK ? IMAGE_BYTES : 0);
            erase();
            const uint8_t saved = settings_save(gains, params);
            printf(" %u ", saved);
            print_hex(eeprom + IMAGE_ADDRESS, IMAGE_BYTES);
            printf(" %u %d\n", writes, outside_erased() ? 1 : 0);
        } else if (line[0] == 'D') {
            uint8_t image[IMAGE_BYTES];
            if (unhex(word(line, 1), image, IMAGE_BYTES) != IMAGE_BYTES) bad_request(line);
            uint8_t gains[SIZE_SET_GAINS], params[SIZE_SET_PARAMS];
            memset(gains, 0xA5, sizeof gains);
            memset(params, 0xA5, sizeof params);
            printf("D %u ", settings_decode(image, gains, params));
            print_hex(gains, SIZE_SET_GAINS);
            printf(" ");
            print_hex(params, SIZE_SET_PARAMS);
            erase();
            memcpy(eeprom + IMAGE_ADDRESS, image, IMAGE_BYTES);
            memset(gains, 0xA5, sizeof gains);
            memset(params, 0xA5, sizeof params);
            printf(" %u ", settings_load(gains, params));
            print_hex(gains, SIZE_SET_GAINS);
            printf(" ");
            print_hex(params, SIZE_SET_PARAMS);
            printf("\n");
        } else if (line[0] == 'W') {
            uint8_t gains[SIZE_SET_GAINS], params[SIZE_SET_PARAMS], image[IMAGE_BYTES];
            erase();
            if (unhex(word(line, 1), eeprom + SLOT_0_ADDRESS, 2 * SLOT_BYTES) != 2 * SLOT_BYTES
                || unhex(word(line, 2), gains, SIZE_SET_GAINS) != SIZE_SET_GAINS
                || unhex(word(line, 3), params, SIZE_SET_PARAMS) != SIZE_SET_PARAMS) {
                bad_request(line);
            }
            const SettingsFound found = settings_find(image);
            printf("W %u %u %u ", found.check, found.slot, found.generation);
            const uint8_t saved = settings_save(gains, params);
            printf("%u %u ", saved, writes);
            print_hex(eeprom + SLOT_0_ADDRESS, 2 * SLOT_BYTES);
            printf("\n");
        } else if (line[0] == 'S') {
            unsigned check, applied;
            if (sscanf(line, "S %u %u", &check, &applied) != 2) bad_request(line);
            printf("S %u\n", settings_status((uint8_t)check, applied != 0));
        } else {
            bad_request(line);
        }
    }
    return 0;
}
