// The robot's end of the link: frames in, replies out, and nothing about
// robots. A port, operation for operation, of shared/protocol/endpoint.py
// (docs/protocol.md §6): the same bytes out for the same bytes in.
//   * the streaming decoder and its reject counters (frame.h);
//   * the retransmit cache: a command with the same seq, id and CRC as one of
//     the last HISTORY gets the reply it got the first time, byte for byte,
//     and is not handed on again;
//   * advisory NACKs for a damaged command whose header survived (bad CRC,
//     bad length, unknown id), so the host retransmits at once;
//   * the leading 0x00: the first frame after boot, and the first after a
//     rejected chunk, come after one 0x00.
//
// Each decoded command goes to handler.handle_command(endpoint, command,
// now_ms), which builds its one reply with endpoint.reply / ack / nack (or
// none: nothing is sent, as a handler returning b"" in endpoint.py);
// handler.state() is the state a NACK reports. Bytes out go to a sink with
// write(const uint8_t *data, uint8_t n).
//
// RAM: HISTORY + 1 reply slots of MAX_FRAME_BYTES (one is always free: it
// takes the reply being built, an advisory NACK or telemetry), the decoder's
// 61-byte buffer and counters; no heap.
#ifndef ALEX_ENDPOINT_H
#define ALEX_ENDPOINT_H
#include <stdint.h>
#include "frame.h"

namespace alex_uno {

static const uint8_t HISTORY = 4;

// A decoded command, valid during handle_command.
struct Command {
    uint8_t seq;
    uint8_t msg_id;
    uint8_t length;          // == PAYLOAD_SIZE[msg_id]
    const uint8_t *payload;  // little-endian fields (get_le16, get_le32, first_out_of_range)
};

// The advisory NACK's code for a reject, or ERR_NONE for a reject that gets
// no answer. REJECT_SHORT is absent on purpose: a chunk too short for a
// header has no seq or id to answer (docs/protocol.md §6.3).
static inline uint8_t reject_error(uint8_t result) {
    switch (result) {
    case REJECT_CRC: return ERR_BAD_CRC;
    case REJECT_LENGTH: return ERR_BAD_LENGTH;
    case REJECT_UNKNOWN_ID: return ERR_UNKNOWN_ID;
    case REJECT_KIND: return ERR_UNKNOWN_ID;
    default: return ERR_NONE;
    }
}

template <class Handler>
class Endpoint {
public:
    FrameDecoder decoder;
    uint32_t nacks_sent;
    uint32_t duplicates;
    uint32_t last_rx_ms;
    uint8_t telemetry_seq;
    uint8_t last_error;
    bool lead_zero;

    explicit Endpoint(Handler &handler, uint32_t now_ms = 0) : handler_(handler) {
        for (uint8_t s = 0; s <= HISTORY; ++s)
            for (uint8_t i = 0; i < MAX_FRAME_BYTES; ++i) slots_[s][i] = 0;
        power_on(now_ms);
    }

    // Everything a reset forgets.
    void power_on(uint32_t now_ms) {
        decoder.reset();
        clear_counters();
        forget_history();
        lead_zero = true;
        last_rx_ms = now_ms;
        telemetry_seq = 0;
        last_error = ERR_NONE;
        reply_length_ = 0;
    }

    void clear_counters() {
        for (uint8_t i = 0; i < N_RESULTS; ++i) decoder.counts[i] = 0;
        nacks_sent = 0;
        duplicates = 0;
    }

    // After a HELLO: a new host's sequence numbers start afresh. The reply
    // being built (in the free slot) is not touched.
    void forget_history() { history_count_ = 0; }

    uint8_t history_size() const { return history_count_; }

    // Feeds one received byte; whatever it completes goes to sink.
    template <class Sink>
    void receive_byte(uint8_t byte, uint32_t now_ms, Sink &sink) {
        const uint8_t result = decoder.feed_byte(byte);
        if (result == RESULT_EMPTY) return;
        const uint8_t *reply = 0;
        uint8_t length = 0;
        if (result == RESULT_FRAME) {
            last_rx_ms = now_ms;
            if (decoder.kind == KIND_COMMAND) length = command(now_ms, reply);
        } else {
            lead_zero = true;  // the line is noisy: end any partial frame first
            const uint8_t error = reject_error(result);
            if (decoder.header_valid && decoder.version == PROTOCOL_VERSION
                    && decoder.kind == KIND_COMMAND && error != ERR_NONE) {
                reply_length_ = 0;
                nack(decoder.seq, decoder.msg_id, error);
                reply = slots_[free_slot_];
                length = reply_length_;
            }
        }
        if (length) {
            if (lead_zero) {
                const uint8_t zero = DELIMITER;
                sink.write(&zero, 1);
                lead_zero = false;
            }
            sink.write(reply, length);
        }
    }

    template <class Sink>
    void receive(const uint8_t *data, uint16_t n, uint32_t now_ms, Sink &sink) {
        for (uint16_t i = 0; i < n; ++i) receive_byte(data[i], now_ms, sink);
    }

    // -- frames out (the handler builds its reply with these) -----------------
    void reply(uint8_t seq, uint8_t msg_id, const uint8_t *payload, uint8_t size) {
        reply_length_ = encode_frame(slots_[free_slot_], KIND_REPLY, seq, msg_id, payload, size);
    }

    void ack(uint8_t seq, uint8_t command_id) { reply(seq, ID_ACK, &command_id, 1); }

    void nack(uint8_t seq, uint8_t command_id, uint8_t error, uint8_t detail = NO_DETAIL) {
        ++nacks_sent;
        last_error = error;
        const uint8_t payload[SIZE_NACK] = {command_id, error, detail, handler_.state()};
        reply(seq, ID_NACK, payload, SIZE_NACK);
    }

    // Sends a TELEMETRY frame of payload (SIZE_TELEMETRY bytes) to sink with the
    // next telemetry seq, after a 0x00 if one is due; false (and nothing sent,
    // no seq used) if the payload cannot fit a frame.
    template <class Sink>
    bool telemetry(const uint8_t *payload, uint8_t size, Sink &sink) {
        uint8_t *out = slots_[free_slot_];
        const uint8_t length = encode_frame(out, KIND_TELEMETRY, telemetry_seq, ID_TELEMETRY,
                                            payload, size);
        if (!length) return false;
        telemetry_seq = (uint8_t)(telemetry_seq + 1);
        if (lead_zero) {
            const uint8_t zero = DELIMITER;
            sink.write(&zero, 1);
            lead_zero = false;
        }
        sink.write(out, length);
        return true;
    }

private:
    struct Entry {
        uint8_t seq;
        uint8_t msg_id;
        uint16_t crc;
        uint8_t length;  // of the reply; 0: none was sent
        uint8_t slot;
    };

    // A decoded COMMAND: re-answers a retransmit from the cache, else hands it
    // to the handler and caches its reply. Returns the reply's length.
    uint8_t command(uint32_t now_ms, const uint8_t *&reply_out) {
        const uint8_t seq = decoder.seq;
        const uint8_t msg_id = decoder.msg_id;
        const uint16_t crc = decoder.crc;
        for (uint8_t k = 0; k < history_count_; ++k) {
            const Entry &entry = history_[k];
            if (entry.seq == seq && entry.msg_id == msg_id && entry.crc == crc) {
                ++duplicates;
                reply_out = slots_[entry.slot];
                return entry.length;
            }
        }
        Command cmd;
        cmd.seq = seq;
        cmd.msg_id = msg_id;
        cmd.length = decoder.payload_length;
        cmd.payload = decoder.payload();
        reply_length_ = 0;
        handler_.handle_command(*this, cmd, now_ms);
        // Append, dropping the oldest past HISTORY (append, then pop(0) in endpoint.py).
        if (history_count_ == HISTORY) {
            for (uint8_t k = 1; k < HISTORY; ++k) history_[k - 1] = history_[k];
            --history_count_;
        }
        Entry &added = history_[history_count_];
        added.seq = seq;
        added.msg_id = msg_id;
        added.crc = crc;
        added.length = reply_length_;
        added.slot = free_slot_;
        ++history_count_;
        reply_out = slots_[free_slot_];
        free_slot_ = unused_slot();
        return reply_length_;
    }

    // A slot no cache entry holds (there are HISTORY + 1 slots).
    uint8_t unused_slot() const {
        for (uint8_t s = 0; s <= HISTORY; ++s) {
            bool used = false;
            for (uint8_t k = 0; k < history_count_; ++k) used = used || history_[k].slot == s;
            if (!used) return s;
        }
        return 0;  // unreachable: HISTORY entries hold at most HISTORY slots
    }

    Handler &handler_;
    uint8_t slots_[HISTORY + 1][MAX_FRAME_BYTES];
    Entry history_[HISTORY];
    uint8_t history_count_;
    uint8_t free_slot_ = 0;
    uint8_t reply_length_;
};

}  // namespace alex_uno
#endif
