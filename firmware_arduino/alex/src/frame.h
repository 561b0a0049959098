// Frames on the wire and the streaming decoder that never loses sync: a port,
// operation for operation, of shared/protocol/frame.py (docs/protocol.md §2).
//
//     frame   = COBS(header || payload) || trailer || 0x00
//     header  = version, kind, seq, msg_id                       (4 bytes)
//     trailer = the CRC-16/IBM-SDLC of the COBS bytes, 7 bits a byte, top bit set:
//               t0 = 0x80 | crc[6:0], t1 = 0x80 | crc[13:7], t2 = 0x80 | crc[15:14]
//
// Hardware-free (avr-g++ and the host g++, C++11), no heap, fixed buffers sized
// from MAX_FRAME_BYTES. The decoder keeps one 61-byte buffer and decodes COBS
// in place in it (frame.py uses a second buffer; the bytes and results are the
// same, since a chunk's bytes are never read again after its delimiter).
#ifndef ALEX_FRAME_H
#define ALEX_FRAME_H
#include <stdint.h>
#include "cobs.h"
#include "crc16.h"
#include "progmem.h"
#include "protocol_table.h"

namespace alex_uno {

static const uint8_t HEADER_BYTES = 4;
static const uint8_t TRAILER_BYTES = 3;
static const uint8_t DELIMITER = 0;
// Encoded bytes between delimiters: everything but the delimiter itself.
static const uint8_t MAX_ENCODED_BYTES = MAX_FRAME_BYTES - 1;
static const uint8_t MAX_COBS_BYTES = MAX_ENCODED_BYTES - TRAILER_BYTES;
static const uint8_t MAX_RAW_BYTES = MAX_COBS_BYTES - 1;  // COBS adds one byte below 254
static const uint8_t MAX_PAYLOAD_BYTES = MAX_RAW_BYTES - HEADER_BYTES;
static const uint8_t MIN_ENCODED_BYTES = HEADER_BYTES + 1 + TRAILER_BYTES;
static const uint8_t FRAME_OVERHEAD_BYTES = HEADER_BYTES + 1 + TRAILER_BYTES + 1;
static_assert(MAX_RAW_BYTES < 254, "frames rely on COBS's one-byte overhead and in-place encoding");

// What the decoder says about each delimited chunk; also the index into
// FrameDecoder::counts (frame.py's RESULT_NAMES order).
static const uint8_t RESULT_EMPTY = 0;       // two delimiters in a row: not an error
static const uint8_t RESULT_FRAME = 1;       // a valid frame
static const uint8_t REJECT_OVERSIZE = 2;    // more than MAX_ENCODED_BYTES before the delimiter
static const uint8_t REJECT_SHORT = 3;       // too few bytes for header and trailer
static const uint8_t REJECT_CRC = 4;         // malformed trailer or CRC mismatch
static const uint8_t REJECT_COBS = 5;        // CRC fine but not valid COBS (a sender bug)
static const uint8_t REJECT_VERSION = 6;     // another protocol version (HELLO/VERSION excepted)
static const uint8_t REJECT_KIND = 7;        // kind byte unknown, or wrong for this id
static const uint8_t REJECT_UNKNOWN_ID = 8;
static const uint8_t REJECT_LENGTH = 9;      // payload size wrong for this id
static const uint8_t N_RESULTS = 10;

// The CRC a trailer holds, or -1 if it is malformed.
static inline int32_t trailer_value(uint8_t t0, uint8_t t1, uint8_t t2) {
    if ((t0 & t1 & t2 & 0x80) == 0 || (t2 & 0x7C)) return -1;
    return (int32_t)((uint16_t)(t0 & 0x7F) | (uint16_t)((uint16_t)(t1 & 0x7F) << 7)
                     | (uint16_t)((uint16_t)(t2 & 0x03) << 14));
}

// Encodes one frame into out, which has room for MAX_FRAME_BYTES + 1 bytes
// (MAX_FRAME_BYTES without lead); returns its length (delimiter included), or
// 0 if the payload exceeds MAX_PAYLOAD_BYTES (frame.py raises). With lead, the
// frame comes after one 0x00. payload must not overlap out.
static inline uint8_t encode_frame(uint8_t *out, uint8_t kind, uint8_t seq, uint8_t msg_id,
                                   const uint8_t *payload, uint8_t size,
                                   uint8_t version = PROTOCOL_VERSION, bool lead = false) {
    if (size > MAX_PAYLOAD_BYTES) return 0;
    const uint8_t start = lead ? 1 : 0;
    out[0] = DELIMITER;
    uint8_t *raw = out + start + 1;  // header || payload one byte ahead, then COBS in place
    raw[0] = version;
    raw[1] = kind;
    raw[2] = seq;
    raw[3] = msg_id;
    for (uint8_t i = 0; i < size; ++i) raw[HEADER_BYTES + i] = payload[i];
    const uint8_t n = (uint8_t)(start + cobs_encode_short(out + start, raw, (uint8_t)(HEADER_BYTES + size)));
    const uint16_t crc = crc16(out + start, (uint16_t)(n - start));
    uint8_t *const trailer = out + n;
    trailer[0] = (uint8_t)(0x80 | (crc & 0x7F));
    trailer[1] = (uint8_t)(0x80 | ((crc >> 7) & 0x7F));
    trailer[2] = (uint8_t)(0x80 | (crc >> 14));
    trailer[3] = DELIMITER;
    return (uint8_t)(n + 4);
}

// encode_frame into a buffer on the stack, then to sink.write(data, n) in one
// piece: the frame lives only while it is written, so nothing holds a frame
// between two (the retransmit cache keeps what rebuilds a reply, endpoint.h).
// Returns the frame's length as encode_frame does (0, nothing written, for a
// payload beyond MAX_PAYLOAD_BYTES).
template <class Sink>
static __attribute__((noinline)) uint8_t write_frame(Sink &sink, uint8_t kind, uint8_t seq,
                                                     uint8_t msg_id, const uint8_t *payload,
                                                     uint8_t size, bool lead,
                                                     uint8_t version = PROTOCOL_VERSION) {
    uint8_t out[MAX_FRAME_BYTES + 1];
    const uint8_t length = encode_frame(out, kind, seq, msg_id, payload, size, version, lead);
    if (length) sink.write(out, length);
    return length;
}

// The whole frame's length for a payload of payload_bytes (frame_length in frame.py).
static inline uint8_t frame_length(uint8_t payload_bytes) {
    return (uint8_t)(cobs_encoded_length((uint16_t)(HEADER_BYTES + payload_bytes)) + TRAILER_BYTES + 1);
}

// The kind of id (KIND_OF_ID[id] in messages.py; 0: no such id) and, in size,
// its payload bytes (PAYLOAD_SIZE[id]; 0xff: no such id), from the generated
// runs of ids (protocol_table.h).
static inline uint8_t message_kind(uint8_t id, uint8_t &size) {
    const uint8_t *sizes = MESSAGE_SIZES;
    for (uint8_t r = 0; r < N_MESSAGE_RUNS; ++r) {
        const uint8_t offset = (uint8_t)(id - ALEX_READ_BYTE(&MESSAGE_RUNS[r][0]));
        const uint8_t count = ALEX_READ_BYTE(&MESSAGE_RUNS[r][1]);
        if (offset < count) {
            size = ALEX_READ_BYTE(sizes + offset);
            return ALEX_READ_BYTE(&MESSAGE_RUNS[r][2]);
        }
        sizes += count;
    }
    size = 0xFF;
    return 0;
}

// The payload bytes of id; 0xff: no such id.
static inline uint8_t payload_size(uint8_t id) {
    uint8_t size;
    message_kind(id, size);
    return size;
}

// A streaming state machine: feed it bytes one at a time. Bytes collect in
// buffer until a delimiter; each delimited chunk is then checked in order
// (size, trailer, CRC, COBS, version, kind, id, payload size) and is either a
// frame or one counted kind of reject. Whatever a chunk held, the byte after
// its delimiter starts a fresh frame.
//
// After feed_byte() returns RESULT_FRAME, the frame is in version, kind, seq,
// msg_id, payload_length and payload() (valid until the next byte). After a
// reject with a readable header, header_valid is true and the same fields
// describe the rejected frame (a responder NACKs it).
class FrameDecoder {
public:
    uint8_t buffer[MAX_ENCODED_BYTES];  // the chunk; after a delimiter, its decoded bytes
    uint8_t count;
    bool overflow;
    uint32_t counts[N_RESULTS];
    uint32_t bytes_in;
    uint8_t version, kind, seq, msg_id, payload_length;
    bool header_valid;
    uint16_t crc;  // the last frame's CRC: with seq and id, what identifies a retransmit

    // Every field 0 (false), the buffer too: one byte loop over the object
    // (it holds integers and bytes only), not a store per field.
    FrameDecoder() {
        for (uint8_t *b = (uint8_t *)this; b != (uint8_t *)(this + 1); ++b) *b = 0;
    }

    const uint8_t *payload() const { return buffer + HEADER_BYTES; }
    uint32_t frames() const { return counts[RESULT_FRAME]; }
    // Delimited chunks thrown away (each one is a resynchronisation).
    uint32_t rejects() const {
        uint32_t total = 0;
        for (uint8_t i = REJECT_OVERSIZE; i < N_RESULTS; ++i) total += counts[i];
        return total;
    }

    // Drops a partial frame (the counters stay).
    void reset() {
        count = 0;
        overflow = false;
    }

    // RESULT_EMPTY (0) while a frame is collecting, else a result code.
    uint8_t feed_byte(uint8_t byte) {
        ++bytes_in;
        if (byte) {
            if (count < MAX_ENCODED_BYTES) {
                buffer[count] = byte;
                ++count;
            } else {
                overflow = true;
            }
            return RESULT_EMPTY;
        }
        const uint8_t result = finish();
        ++counts[result];
        count = 0;
        overflow = false;
        return result;
    }

private:
    uint8_t finish() {
        header_valid = false;
        const uint8_t n = count;
        if (overflow) return REJECT_OVERSIZE;
        if (n == 0) return RESULT_EMPTY;
        if (n < MIN_ENCODED_BYTES) return REJECT_SHORT;
        const uint8_t end = (uint8_t)(n - TRAILER_BYTES);
        const int32_t expected = trailer_value(buffer[end], buffer[end + 1], buffer[end + 2]);
        if (expected < 0 || (int32_t)(uint16_t)(crc16_update(CRC16_INIT, buffer, end) ^ CRC16_XOR_OUT) != expected) {
            // best effort: lets a responder NACK it
            const int16_t raw_n = cobs_decode_into(buffer, buffer, end);
            if (raw_n >= HEADER_BYTES) take_header((uint8_t)raw_n);
            return REJECT_CRC;
        }
        crc = (uint16_t)expected;
        const int16_t raw_n = cobs_decode_into(buffer, buffer, end);
        if (raw_n < 0) return REJECT_COBS;
        if (raw_n < HEADER_BYTES) return REJECT_SHORT;
        take_header((uint8_t)raw_n);
        const uint8_t id = buffer[3];
        if (buffer[0] != PROTOCOL_VERSION && id != ID_HELLO && id != ID_VERSION) return REJECT_VERSION;
        const uint8_t k = buffer[1];
        if (k < KIND_COMMAND || k > KIND_TELEMETRY) return REJECT_KIND;
        uint8_t size;
        const uint8_t id_kind = message_kind(id, size);
        if (id_kind == 0) return REJECT_UNKNOWN_ID;
        if (id_kind != k) return REJECT_KIND;
        if (size != raw_n - HEADER_BYTES) return REJECT_LENGTH;
        return RESULT_FRAME;
    }

    void take_header(uint8_t raw_n) {
        version = buffer[0];
        kind = buffer[1];
        seq = buffer[2];
        msg_id = buffer[3];
        payload_length = (uint8_t)(raw_n - HEADER_BYTES);
        header_valid = true;
    }
};

// Little-endian fields (the payloads' layout).
static inline uint16_t get_le16(const uint8_t *p) { return (uint16_t)(p[0] | (uint16_t)(p[1] << 8)); }
static inline uint32_t get_le32(const uint8_t *p) {
    return (uint32_t)get_le16(p) | ((uint32_t)get_le16(p + 2) << 16);
}
static inline void put_le16(uint8_t *p, uint16_t v) {
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}
static inline void put_le32(uint8_t *p, uint32_t v) {
    put_le16(p, (uint16_t)v);
    put_le16(p + 2, (uint16_t)(v >> 16));
}

// The index of a command's first field outside its range, or -1
// (MessageSpec.out_of_range in messages.py). payload holds the command's whole
// payload (payload_size(msg_id) bytes). Only COMMAND ids have ranges here: -1
// for any other id. Each field is read little-endian into an int32, sign- or
// zero-extended, and compared with its range as an int32 (the generator
// checks that every bound fits one, so an unsigned 4-byte value of 2**31 or
// more, negative here, is below its lowest bound as in messages.py).
static inline int8_t first_out_of_range(uint8_t msg_id, const uint8_t *payload) {
    if (msg_id > MAX_COMMAND_ID) return -1;
    const uint8_t first = ALEX_READ_BYTE(&FIRST_FIELD[msg_id]);
    const uint8_t end = ALEX_READ_BYTE(&FIRST_FIELD[msg_id + 1]);
    for (uint8_t i = first; i < end; ++i) {
        const uint8_t field = ALEX_READ_BYTE(&COMMAND_FIELDS[i]);
        uint8_t n = (uint8_t)((field & FIELD_SIZE_MASK) + 1);
        payload += n;
        // from the top byte down: a shift by 8 is a byte move
        uint32_t value = (field & FIELD_SIGNED) && (payload[-1] & 0x80u) ? 0xFFFFFFFFu : 0u;
        const uint8_t *at = payload;
        do {
            value = (value << 8) | *--at;
        } while (--n);
        // FIELD_RANGES[index]: 8 bytes, so the byte offset is index * 8
        const int32_t *range = (const int32_t *)((const uint8_t *)FIELD_RANGES
                                                 + (uint16_t)((field & FIELD_RANGE_MASK) << 1));
        if ((int32_t)value < (int32_t)ALEX_READ_DWORD(&range[0])
            || (int32_t)value > (int32_t)ALEX_READ_DWORD(&range[1]))
            return (int8_t)(i - first);
    }
    return -1;
}

}  // namespace alex_uno
#endif
