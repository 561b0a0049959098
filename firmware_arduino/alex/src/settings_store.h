// The settings image in EEPROM: a port, check for check, of
// shared/drive/settings_image.py (docs/protocol.md §4, "SAVE and the settings
// image"). Hardware-free: C++11, no heap, no Arduino headers; the EEPROM is
// reached through storage.h, which the hardware layer implements.
//
// API, for the robot (robot.h) — gains and params are the SET_GAINS and
// SET_PARAMS payloads exactly as on the wire (SIZE_SET_GAINS and
// SIZE_SET_PARAMS bytes, little-endian), so a robot that keeps its settings as
// it received them passes them straight through:
//
//   uint8_t settings_save(const uint8_t *gains, const uint8_t *params)
//       SAVE: writes the image into the slot power-on did not choose, sealed
//       by its last write (settings_save_image below: three or four
//       storage_writes, none if the chosen slot already holds the image). Returns IMAGE_OK,
//       or IMAGE_OUT_OF_RANGE and writes nothing if a field is outside its
//       wire range (NACK it ERR_OUT_OF_RANGE, detail NO_DETAIL, as robot.py
//       does). The robot refuses SAVE while a motion runs (ERR_NOT_ALLOWED)
//       and before a HELLO (ERR_NO_SESSION) before calling this: the write
//       takes ~3.4 ms a changed byte.
//   uint8_t settings_load(uint8_t *gains, uint8_t *params)
//       power-on: finds the slot to load (settings_find: the valid one of the
//       newer generation) and returns IMAGE_OK with gains and params filled
//       in, or the check that failed (IMAGE_BLANK, IMAGE_BAD_MAGIC,
//       IMAGE_BAD_VERSION, IMAGE_BAD_CRC, IMAGE_OUT_OF_RANGE) with gains and
//       params untouched. Then the robot applies them as
//       SET_PARAMS and SET_GAINS would; if its integer path refuses them
//       (what SET_* NACKs with detail 255) it falls back to the defaults too.
//   uint8_t settings_status(uint8_t check, bool applied)
//       STATUS.settings for this boot: SETTINGS_DEFAULTS for IMAGE_BLANK,
//       SETTINGS_LOADED for IMAGE_OK that the robot applied, else
//       SETTINGS_REJECTED.
//   uint8_t settings_encode(gains, params, image) / settings_decode(image, gains, params)
//       the same on an image in RAM (IMAGE_BYTES): what the host tests
//       compare with Python byte for byte.
//   SettingsFound settings_find(image)
//   uint8_t settings_save_image(image, found) / settings_load_image(image)
//       save and load on the caller's image with the payloads in place (the
//       robot's: no copies of them).
//
// RAM: a transient IMAGE_BYTES (64 B) on the stack during save and load; no
// static RAM. Two slots (settings_image.py, "Two slots"): a SAVE cut short by
// a reset at any point boots on the settings of before it or on the new ones. The checks and their order are settings_image.decode()'s:
// blank (all 0xFF), magic, layout version, CRC, then each field's range with
// frame.h's first_out_of_range (messages.py's ranges, from protocol_table.h).
#ifndef ALEX_SETTINGS_STORE_H
#define ALEX_SETTINGS_STORE_H
#include <stdint.h>
#include <string.h>
#include "crc16.h"
#include "frame.h"
#include "settings_layout.h"
#include "storage.h"

namespace alex_uno {

static inline bool settings_in_range(const uint8_t *gains, const uint8_t *params) {
    return first_out_of_range(ID_SET_GAINS, gains) < 0
           && first_out_of_range(ID_SET_PARAMS, params) < 0;
}

// The header and CRC of an image whose payloads are in place.
static inline void settings_seal(uint8_t *image) {
    image[0] = IMAGE_MAGIC_0;
    image[1] = IMAGE_MAGIC_1;
    put_le16(image + 2, IMAGE_LAYOUT_VERSION);
    put_le16(image + IMAGE_CRC_OFFSET, crc16(image, IMAGE_CRC_OFFSET));
}

static inline uint8_t settings_encode(const uint8_t *gains, const uint8_t *params,
                                      uint8_t *image) {
    if (!settings_in_range(gains, params)) return IMAGE_OUT_OF_RANGE;
    memcpy(image + IMAGE_GAINS_OFFSET, gains, SIZE_SET_GAINS);
    memcpy(image + IMAGE_PARAMS_OFFSET, params, SIZE_SET_PARAMS);
    settings_seal(image);
    return IMAGE_OK;
}

// settings_decode's checks, in its order, on an image in RAM: IMAGE_OK when
// its payloads (at IMAGE_GAINS_OFFSET, IMAGE_PARAMS_OFFSET) may be applied.
static inline uint8_t settings_check(const uint8_t *image) {
    uint8_t all = EEPROM_ERASED;
    for (uint8_t i = 0; i < IMAGE_BYTES; ++i) all &= image[i];
    if (all == EEPROM_ERASED) return IMAGE_BLANK;
    if (image[0] != IMAGE_MAGIC_0 || image[1] != IMAGE_MAGIC_1) return IMAGE_BAD_MAGIC;
    if (get_le16(image + 2) != IMAGE_LAYOUT_VERSION) return IMAGE_BAD_VERSION;
    if (get_le16(image + IMAGE_CRC_OFFSET) != crc16(image, IMAGE_CRC_OFFSET)) return IMAGE_BAD_CRC;
    if (!settings_in_range(image + IMAGE_GAINS_OFFSET, image + IMAGE_PARAMS_OFFSET)) {
        return IMAGE_OUT_OF_RANGE;
    }
    return IMAGE_OK;
}

static inline uint8_t settings_decode(const uint8_t *image, uint8_t *gains, uint8_t *params) {
    const uint8_t check = settings_check(image);
    if (check != IMAGE_OK) return check;
    memcpy(gains, image + IMAGE_GAINS_OFFSET, SIZE_SET_GAINS);
    memcpy(params, image + IMAGE_PARAMS_OFFSET, SIZE_SET_PARAMS);
    return IMAGE_OK;
}

// The two slots (settings_image.py, "Two slots"; docs/protocol.md §4): each
// an image and its generation byte, slot 0 at IMAGE_ADDRESS.
static const uint8_t NO_SLOT = 0xFF;

struct SettingsFound {
    uint8_t check;       // IMAGE_OK, or the check that failed (settings_image.find)
    uint8_t slot;        // the slot power-on loads, or NO_SLOT
    uint8_t generation;  // its generation (0 with NO_SLOT)
};

static inline uint16_t settings_slot_address(uint8_t slot) {
    static_assert(SLOT_1_ADDRESS == SLOT_0_ADDRESS + SLOT_BYTES, "slot 1 follows slot 0");
    return SLOT_0_ADDRESS + (slot ? SLOT_BYTES : 0);
}

// One EEPROM byte in or out: out of line, every single-byte access is a call
// with no byte of stack to address (smaller on the AVR than storage_* inline).
__attribute__((noinline)) static uint8_t settings_get_byte(uint16_t address) {
    uint8_t byte;
    storage_read(address, &byte, 1);
    return byte;
}

__attribute__((noinline)) static void settings_put_byte(uint16_t address, uint8_t byte) {
    storage_write(address, &byte, 1);
}

static inline uint8_t settings_generation(uint8_t slot) {
    return settings_get_byte(settings_slot_address(slot) + SLOT_GENERATION_OFFSET) ^ GENERATION_XOR;
}

// settings_image.newer(): a ahead of b by 1..GENERATION_NEWER_SPAN - 1, modulo 256.
static inline bool settings_newer(uint8_t a, uint8_t b) {
    return (uint8_t)(a - b - 1) < (uint8_t)(GENERATION_NEWER_SPAN - 1);
}

// settings_image.find(): the slot of the newer generation is read into image
// and checked first, the other only if it fails; image then holds the slot
// found (when check is IMAGE_OK). Both failing: the first's check, or the
// second's if the first is blank.
static inline SettingsFound settings_find(uint8_t *image) {
    const uint8_t g0 = settings_generation(0);
    const uint8_t g1 = settings_generation(1);
    uint8_t slot = settings_newer(g1, g0) ? 1 : 0;
    SettingsFound found = {IMAGE_BLANK, NO_SLOT, 0};
    for (uint8_t i = 0; i < SLOT_COUNT; ++i, slot ^= 1) {
        storage_read(settings_slot_address(slot), image, IMAGE_BYTES);
        const uint8_t check = settings_check(image);
        if (check == IMAGE_OK) {
            found.check = IMAGE_OK;
            found.slot = slot;
            found.generation = slot ? g1 : g0;
            return found;
        }
        if (found.check == IMAGE_BLANK) found.check = check;
    }
    return found;
}

// Whether a slot's image is image, byte for byte (read one byte at a time:
// no second buffer).
static inline bool settings_slot_holds(uint8_t slot, const uint8_t *image) {
    const uint16_t address = settings_slot_address(slot);
    for (uint8_t i = 0; i < IMAGE_BYTES; ++i) {
        if (settings_get_byte(address + i) != image[i]) return false;
    }
    return true;
}

// The robot's forms, on its own image (IMAGE_BYTES on its stack) with the
// payloads in place, no copies. SAVE: newest = settings_find(image) first,
// then the two payloads written at IMAGE_GAINS_OFFSET and IMAGE_PARAMS_OFFSET,
// then settings_save_image(image, newest); power-on reads them there after
// settings_load_image returns IMAGE_OK. The same checks, writes and results
// as settings_save and settings_load.
//
// settings_image.save_writes(), write for write: nothing if newest's slot
// already holds the image; else into the other slot (slot 0 if none), with
// newest's generation + 1 (0 if none): the seal byte unsealed (if it holds
// the magic), the rest of the image, the generation byte, and the seal last,
// so the slot validates only once it is whole.
static inline uint8_t settings_save_image(uint8_t *image, const SettingsFound &newest) {
    if (!settings_in_range(image + IMAGE_GAINS_OFFSET, image + IMAGE_PARAMS_OFFSET)) {
        return IMAGE_OUT_OF_RANGE;
    }
    settings_seal(image);
    uint8_t target = 0;
    uint8_t number = 0;
    if (newest.slot != NO_SLOT) {
        if (settings_slot_holds(newest.slot, image)) return IMAGE_OK;
        target = newest.slot ^ 1;
        number = (uint8_t)(newest.generation + 1);
    }
    static_assert(SLOT_SEAL_OFFSET == 0, "the seal is the image's first byte");
    const uint16_t address = settings_slot_address(target);
    // Unsealed first, unless its seal is anything but the magic already: a
    // write there could then seal a whole image a cut SAVE left unsealed.
    if (settings_get_byte(address) == IMAGE_MAGIC_0) settings_put_byte(address, SLOT_UNSEALED);
    storage_write(address + 1, image + 1, IMAGE_BYTES - 1);
    settings_put_byte(address + SLOT_GENERATION_OFFSET, number ^ GENERATION_XOR);
    settings_put_byte(address, IMAGE_MAGIC_0);
    return IMAGE_OK;
}

static inline uint8_t settings_load_image(uint8_t *image) {
    return settings_find(image).check;
}

static inline uint8_t settings_save(const uint8_t *gains, const uint8_t *params) {
    uint8_t image[IMAGE_BYTES];
    const SettingsFound newest = settings_find(image);
    memcpy(image + IMAGE_GAINS_OFFSET, gains, SIZE_SET_GAINS);
    memcpy(image + IMAGE_PARAMS_OFFSET, params, SIZE_SET_PARAMS);
    return settings_save_image(image, newest);
}

static inline uint8_t settings_load(uint8_t *gains, uint8_t *params) {
    uint8_t image[IMAGE_BYTES];
    const uint8_t check = settings_load_image(image);
    if (check != IMAGE_OK) return check;
    memcpy(gains, image + IMAGE_GAINS_OFFSET, SIZE_SET_GAINS);
    memcpy(params, image + IMAGE_PARAMS_OFFSET, SIZE_SET_PARAMS);
    return IMAGE_OK;
}

static inline uint8_t settings_status(uint8_t check, bool applied) {
    if (check == IMAGE_BLANK) return SETTINGS_DEFAULTS;
    return check == IMAGE_OK && applied ? SETTINGS_LOADED : SETTINGS_REJECTED;
}

}  // namespace alex_uno
#endif
