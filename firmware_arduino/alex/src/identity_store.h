// The robot's identity in the EEPROM: a port of shared/drive/identity.py.
// robot_id (drawn at the first HELLO a blank EEPROM sees, then kept) and
// boot_count (one more at every power-on), little-endian, behind a CRC-16,
// at IDENTITY_ADDRESS (drive_config.h, from identity.py), over storage.h.
// GET_IDENTITY reports them, so a host that reconnects can tell the same
// robot in the same boot, the same robot rebooted, and another robot. The
// robot keeps the record as stored (its first six bytes are GET_IDENTITY's):
// fewer bytes of flash than fields and a conversion each way.
#ifndef ALEX_IDENTITY_STORE_H
#define ALEX_IDENTITY_STORE_H
#include <stdint.h>
#include "crc16.h"
#include "drive_config.h"
#include "drive_fixed.h"
#include "frame.h"
#include "storage.h"

// The seed of a new robot id: on the Uno the timers at the first HELLO
// (hal/clock.cpp), a moment the host's timing sets, not the board's.
uint32_t identity_seed();

namespace alex_uno {

static const uint8_t IDENTITY_CRC_OFFSET = IDENTITY_BYTES - 2;

// identity.py write: the CRC of the first six bytes, then the record stored.
ALEX_CONFIG_CODE void identity_store(uint8_t *record) {
    put_le16(record + IDENTITY_CRC_OFFSET, crc16(record, IDENTITY_CRC_OFFSET));
    storage_write(IDENTITY_ADDRESS, record, IDENTITY_BYTES);
}

// Whether the record holds a robot id (not NO_ROBOT_ID, 0).
static inline bool identity_has_id(const uint8_t *record) {
    static_assert(NO_ROBOT_ID == 0, "no id is four zero bytes");
    return (record[0] | record[1] | record[2] | record[3]) != 0;
}

// identity.py power_on: the stored record with its boot count one more
// (written back), or robot_id NO_ROBOT_ID and boot count 0 (nothing written)
// for a board without a valid one.
ALEX_CONFIG_CODE void identity_power_on(uint8_t *record) {
    storage_read(IDENTITY_ADDRESS, record, IDENTITY_BYTES);
    if (get_le16(record + IDENTITY_CRC_OFFSET) != crc16(record, IDENTITY_CRC_OFFSET)
            || !identity_has_id(record)) {
        for (uint8_t i = 0; i < IDENTITY_BYTES; ++i) record[i] = 0;
        return;
    }
    if (++record[4] == 0) ++record[5];  // boot_count, little-endian, wraps
    identity_store(record);
}

// identity.py new_robot_id: the first HELLO of a board without an id draws
// it from now_ms and the timers.
ALEX_CONFIG_CODE void identity_draw(uint8_t *record, uint32_t now_ms) {
    if (identity_has_id(record)) return;
    uint32_t id = now_ms ^ identity_seed();
    if (id == NO_ROBOT_ID) id = 1;
    put_le32(record, id);
    identity_store(record);
}

}  // namespace alex_uno
#endif
