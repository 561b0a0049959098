// Consistent Overhead Byte Stuffing: a port, operation for operation, of
// shared/protocol/cobs.py (the whole-buffer reference; frame.h uses it in
// place). A block is a code byte n (1..255) and n-1 non-zero bytes; a block
// with n < 255 stands for its data and one 0x00, except the last block, whose
// implied zero is dropped. Hardware-free (avr-g++ and the host g++).
#ifndef ALEX_COBS_H
#define ALEX_COBS_H
#include <stdint.h>

namespace alex_uno {

// Worst-case COBS length of raw_length bytes.
static inline uint16_t cobs_encoded_length(uint16_t raw_length) {
    return (uint16_t)(raw_length + 1 + raw_length / 254);
}

// Encodes data[0:n] into out (room for cobs_encoded_length(n)); returns the
// encoded length. Byte-identical to cobs.py (no trailing block after a final
// full 254-byte run). In place (data == out + 1) is allowed while n < 254:
// every byte is then read before its position is written.
static inline uint16_t cobs_encode_into(uint8_t *out, const uint8_t *data, uint16_t n) {
    uint16_t code_at = 0;
    uint16_t write = 1;
    uint8_t code = 1;
    for (uint16_t i = 0; i < n; ++i) {
        const uint8_t byte = data[i];
        if (byte) {
            out[write] = byte;
            ++write;
            ++code;
        }
        if (!byte || code == 0xFF) {
            out[code_at] = code;
            code = 1;
            code_at = write;
            if (!byte || i + 1 < n) ++write;
        }
    }
    if (code_at < write) out[code_at] = code;
    return write;
}

// cobs_encode_into for n < 254 (a frame's header and payload), smaller: the
// same bytes. Below 254 bytes no block fills up (a code counts at most n + 1
// < 255), so a block ends at a zero byte only, and the indices fit 8 bits
// (here pointers). In place (data == out + 1) as above.
static inline uint8_t cobs_encode_short(uint8_t *out, const uint8_t *data, uint8_t n) {
    uint8_t *code_at = out;
    uint8_t *write = out + 1;
    uint8_t code = 1;
    for (const uint8_t *const end = data + n; data != end; ++data) {
        const uint8_t byte = *data;
        if (byte) {
            *write++ = byte;
            ++code;
        } else {
            *code_at = code;
            code = 1;
            code_at = write++;
        }
    }
    *code_at = code;
    return (uint8_t)(write - out);
}

// Decodes data[0:n] into out (room for n bytes); returns the decoded length,
// or -1 if data is not valid COBS (a zero byte, or a block running past the
// end). In place (out == data) is allowed: the write position never passes
// the read position.
static inline int16_t cobs_decode_into(uint8_t *out, const uint8_t *data, uint16_t n) {
    // cobs.py's read and write indices, as pointers (cheaper on the AVR)
    const uint8_t *read = data;
    const uint8_t *const end = data + n;
    uint8_t *write = out;
    while (read < end) {
        const uint8_t code = *read;
        if (code == 0) return -1;
        ++read;
        if (code - 1 > end - read) return -1;  // the block runs past the end
        const uint8_t *const block_end = read + (code - 1);
        while (read < block_end) {
            const uint8_t byte = *read;
            if (byte == 0) return -1;
            *write = byte;
            ++write;
            ++read;
        }
        if (code != 0xFF && read < end) {
            *write = 0;
            ++write;
        }
    }
    return (int16_t)(write - out);
}

}  // namespace alex_uno
#endif
