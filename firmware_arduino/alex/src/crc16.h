// CRC-16/IBM-SDLC (the HDLC FCS, CRC-16/X-25): a port of shared/protocol/crc16.py.
// Width 16, poly 0x1021 reflected (0x8408), init 0xFFFF, final xor 0xFFFF;
// check("123456789") == 0x906E. Hardware-free (avr-g++ and the host g++).
//
// One byte is folded in without a table, with the byte-wise form avr-libc
// documents for _crc_ccitt_update() (and, on the AVR, that function itself):
// the same register, bit for bit, as crc16.py's 256-entry table and as the
// bitwise loop of docs/protocol.md §2.2 (the host tests check all three agree).
#ifndef ALEX_CRC16_H
#define ALEX_CRC16_H
#include <stdint.h>
#ifdef __AVR__
#include <util/crc16.h>
#endif

namespace alex_uno {

static const uint16_t CRC16_INIT = 0xFFFF;
static const uint16_t CRC16_XOR_OUT = 0xFFFF;
static const uint16_t CRC16_CHECK = 0x906E;

// One byte into a raw register (no final xor). On the AVR this is avr-libc's
// _crc_ccitt_update(), the same formula in hand-written assembly; the AVR
// replay (tools/bench/avr_protocol.py) checks it gives the same frames.
static inline uint16_t crc16_update_byte(uint16_t crc, uint8_t byte) {
#ifdef __AVR__
    return _crc_ccitt_update(crc, byte);
#else
    byte ^= (uint8_t)crc;
    byte ^= (uint8_t)(byte << 4);
    return (uint16_t)(((uint16_t)((uint16_t)byte << 8) | (uint8_t)(crc >> 8))
                      ^ (uint8_t)(byte >> 4) ^ (uint16_t)((uint16_t)byte << 3));
#endif
}

// Folds data[0:n] into a raw register (crc16_update in crc16.py).
static inline uint16_t crc16_update(uint16_t crc, const uint8_t *data, uint16_t n) {
    const uint8_t *const end = data + n;
    while (data != end) crc = crc16_update_byte(crc, *data++);
    return crc;
}

// The CRC-16/IBM-SDLC of data[0:n].
static inline uint16_t crc16(const uint8_t *data, uint16_t n) {
    return (uint16_t)(crc16_update(CRC16_INIT, data, n) ^ CRC16_XOR_OUT);
}

}  // namespace alex_uno
#endif
