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
// RAM: the retransmit cache holds what rebuilds each reply, not its frame:
// HISTORY entries of the command's seq, id and CRC and the reply's seq, id and
// payload (MAX_REPLY_PAYLOAD bytes, the table's largest). A frame is encoded
// on the stack as it is sent (frame.h write_frame), so no frame buffer is
// kept: a cached reply is encoded again when it is re-sent, to the same
// bytes. Besides: the decoder's 61-byte buffer and counters; no heap.
#ifndef ALEX_ENDPOINT_H
#define ALEX_ENDPOINT_H
#include <stdint.h>
#include "frame.h"
#include "drive_fixed.h"  // Blank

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

    explicit Endpoint(Handler &handler, uint32_t now_ms = 0)
        : handler_(&handler), head_(0), pending_(0) {
        power_on(now_ms);  // the entries are read only once written
    }

    // Robot's: its power_on() calls power_on() (once, not twice).
    Endpoint(Handler &handler, Blank) : handler_(&handler), head_(0), pending_(0) {}

    // Everything a reset forgets. One copy (the constructor's and the
    // handler's reset call it): configuration time, flash before speed.
    __attribute__((noinline)) void power_on(uint32_t now_ms) {
        decoder.reset();
        clear_counters();
        forget_history();
        lead_zero = true;
        last_rx_ms = now_ms;
        telemetry_seq = 0;
        last_error = ERR_NONE;
    }

    __attribute__((noinline)) void clear_counters() {
        for (uint8_t i = 0; i < N_RESULTS; ++i) decoder.counts[i] = 0;
        nacks_sent = 0;
        duplicates = 0;
    }

    // After a HELLO: a new host's sequence numbers start afresh. The reply
    // being built (in the pending entry) is not touched: the history restarts
    // at that entry, so the HELLO's own reply is the first one cached.
    void forget_history() {
        history_count_ = 0;
        head_ = pending_;
    }

    uint8_t history_size() const { return history_count_; }

    // Feeds one received byte; whatever it completes goes to sink.
    template <class Sink>
    void receive_byte(uint8_t byte, uint32_t now_ms, Sink &sink) {
        const uint8_t result = decoder.feed_byte(byte);
        if (result == RESULT_EMPTY) return;
        if (result == RESULT_FRAME) {
            if (decoder.kind == KIND_COMMAND) {
                // Only a host's command feeds the link watchdog: the robot's
                // own frames echoed back by a looped line, or frames of another
                // protocol version, do not.
                if (decoder.version == PROTOCOL_VERSION) last_rx_ms = now_ms;
                const Entry &entry = command(now_ms);
                if (entry.reply_id != NO_REPLY)
                    send(sink, entry.reply_seq, entry.reply_id, entry.payload, entry.reply_size);
            }
            return;
        }
        lead_zero = true;  // the line is noisy: end any partial frame first
        if (!decoder.header_valid || decoder.kind != KIND_COMMAND) return;
        uint8_t payload[SIZE_NACK];
        if (decoder.version != PROTOCOL_VERSION) {
            // Another version's command: NACK *protocol version*, detail our
            // version, in the host's version (NACK's id and layout are frozen).
            if (result != REJECT_VERSION) return;
            nack_payload(payload, decoder.msg_id, ERR_VERSION, PROTOCOL_VERSION);
            send(sink, decoder.seq, ID_NACK, payload, SIZE_NACK, decoder.version);
            return;
        }
        const uint8_t error = reject_error(result);
        if (error != ERR_NONE) {
            nack_payload(payload, decoder.msg_id, error, NO_DETAIL);
            send(sink, decoder.seq, ID_NACK, payload, SIZE_NACK);
        }
    }

    template <class Sink>
    void receive(const uint8_t *data, uint16_t n, uint32_t now_ms, Sink &sink) {
        for (uint16_t i = 0; i < n; ++i) receive_byte(data[i], now_ms, sink);
    }

    // -- frames out (the handler builds its reply with these) -----------------
    // The reply to the command being handled; the last call wins. A payload
    // longer than any reply's (MAX_REPLY_PAYLOAD) is no reply: nothing is
    // sent (encode_frame refused those beyond MAX_PAYLOAD_BYTES, and the
    // table has no reply between the two).
    __attribute__((noinline)) void reply(uint8_t seq, uint8_t msg_id, const uint8_t *payload,
                                         uint8_t size) {
        Entry &entry = history_[pending_];
        if (size > MAX_REPLY_PAYLOAD) {
            entry.reply_id = NO_REPLY;
            return;
        }
        entry.reply_seq = seq;
        entry.reply_id = msg_id;
        entry.reply_size = size;
        for (uint8_t i = 0; i < size; ++i) entry.payload[i] = payload[i];
    }

    void ack(uint8_t seq, uint8_t command_id) { reply(seq, ID_ACK, &command_id, 1); }

    void nack(uint8_t seq, uint8_t command_id, uint8_t error, uint8_t detail = NO_DETAIL) {
        uint8_t payload[SIZE_NACK];
        nack_payload(payload, command_id, error, detail);
        reply(seq, ID_NACK, payload, SIZE_NACK);
    }

    // Sends a TELEMETRY frame of payload (SIZE_TELEMETRY bytes) to sink with the
    // next telemetry seq, after a 0x00 if one is due; false (and nothing sent,
    // no seq used) if the payload cannot fit a frame.
    template <class Sink>
    bool telemetry(const uint8_t *payload, uint8_t size, Sink &sink) {
        if (size > MAX_PAYLOAD_BYTES) return false;
        write_frame(sink, KIND_TELEMETRY, telemetry_seq, ID_TELEMETRY, payload, size, lead_zero);
        lead_zero = false;
        telemetry_seq = (uint8_t)(telemetry_seq + 1);
        return true;
    }

private:
    static const uint8_t NO_REPLY = 0;  // no message has id 0

    // One retransmit-cache entry: the command's identity and what rebuilds the
    // reply it got (reply_id NO_REPLY: none was sent).
    struct Entry {
        uint8_t seq;
        uint8_t msg_id;
        uint16_t crc;
        uint8_t reply_seq;
        uint8_t reply_id;
        uint8_t reply_size;
        uint8_t payload[MAX_REPLY_PAYLOAD];
    };

    void nack_payload(uint8_t *payload, uint8_t command_id, uint8_t error, uint8_t detail) {
        ++nacks_sent;
        last_error = error;
        payload[0] = command_id;
        payload[1] = error;
        payload[2] = detail;
        payload[3] = handler_->state();
    }

    // A REPLY frame to sink, after a 0x00 if one is due.
    template <class Sink>
    void send(Sink &sink, uint8_t seq, uint8_t msg_id, const uint8_t *payload, uint8_t size,
              uint8_t version = PROTOCOL_VERSION) {
        write_frame(sink, KIND_REPLY, seq, msg_id, payload, size, lead_zero, version);
        lead_zero = false;
    }

    static uint8_t next(uint8_t k) { return (uint8_t)(k + 1 == HISTORY ? 0 : k + 1); }

    // A decoded COMMAND: a retransmit finds its entry in the cache, else the
    // handler runs and its reply is cached. Returns the entry to answer from.
    const Entry &command(uint32_t now_ms) {
        const uint8_t seq = decoder.seq;
        const uint8_t msg_id = decoder.msg_id;
        const uint16_t crc = decoder.crc;
        uint8_t k = head_;
        for (uint8_t n = 0; n < history_count_; ++n, k = next(k)) {  // oldest first, as endpoint.py
            const Entry &entry = history_[k];
            if (entry.seq == seq && entry.msg_id == msg_id && entry.crc == crc) {
                ++duplicates;
                return entry;
            }
        }
        // The entry the reply is built in, and cached in: the next free one,
        // or (the cache full) the oldest, which no one reads again (endpoint.py
        // appends, then drops the oldest past HISTORY).
        uint8_t at = head_;
        for (uint8_t n = 0; n < history_count_ && history_count_ < HISTORY; ++n) at = next(at);
        pending_ = at;
        history_[at].reply_id = NO_REPLY;
        Command cmd;
        cmd.seq = seq;
        cmd.msg_id = msg_id;
        cmd.length = decoder.payload_length;
        cmd.payload = decoder.payload();
        handler_->handle_command(*this, cmd, now_ms);
        if (history_count_ == HISTORY) {
            head_ = next(head_);
            --history_count_;
        }
        ++history_count_;  // the new entry is history_[pending_]: see forget_history
        Entry &added = history_[pending_];
        added.seq = seq;
        added.msg_id = msg_id;
        added.crc = crc;
        return added;
    }

public:
    // The data, all public (the methods above keep to their own): one access
    // control for every data member, and a pointer rather than a reference,
    // make Endpoint standard-layout, so the co-simulation's offsetof into the
    // Robot that holds it is defined (host/sim/avr/firmware_layout.py).
    Handler *handler_;
    Entry history_[HISTORY];  // a ring: history_count_ entries from head_, oldest first
    uint8_t head_;
    uint8_t history_count_;
    uint8_t pending_;  // the entry the command being handled replies in
};

}  // namespace alex_uno
#endif
