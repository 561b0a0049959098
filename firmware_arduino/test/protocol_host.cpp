// Host driver for the protocol core (firmware_arduino/alex/src/crc16.h, cobs.h,
// frame.h, endpoint.h), run by tests/test_firmware_protocol.py under the host
// g++ with AddressSanitizer and UBSan. It reads one request a line on stdin and
// answers one line each; the test computes the same answers with
// shared/protocol and compares. Hex strings; "-" is the empty string.
//   C hex                       -> "C crc bitwise_crc"   CRC-16 (crc16.h, and docs §2.2's loop)
//   E hex | D hex               -> "E hex" | "D hex" or "D -1"   COBS encode / decode
//   F version kind seq id hex L -> "F wire_hex"         one frame (L 1: after a 0x00)
//   S hex                       -> "S kind seq id version payload_hex" per frame, then
//                                  "N c0 .. c9 bytes_in"   a fresh decoder over the stream
//   R id hex                    -> "R index"            first_out_of_range
//   P now                       -> "P"                  a fresh stub handler and endpoint
//   X now hex                   -> "O hex"              endpoint.receive
//   T hex                       -> "O hex"              endpoint.telemetry
//   Q                           -> "Q c0 .. c9 nacks dups last_error tseq history lead rx_ms"
//   Z seed chunks               -> "Z ..."              the fuzz run (see fuzz())
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "../alex/src/endpoint.h"
#include "host_io.h"

using namespace alex_uno;


// -- the stub handler: the same rules as StubHandler in the test ---------------
struct StubHandler {
    uint8_t state_;
    uint32_t executed;
    StubHandler() : state_(0), executed(0) {}
    uint8_t state() const { return state_; }

    template <class E>
    void handle_command(E &ep, const Command &c, uint32_t now_ms) {
        ++executed;
        const int8_t bad = first_out_of_range(c.msg_id, c.payload);
        if (bad >= 0) {
            ep.nack(c.seq, c.msg_id, ERR_OUT_OF_RANGE, (uint8_t)bad);
        } else if (c.msg_id == ID_HELLO) {
            ep.forget_history();
            uint8_t p[SIZE_VERSION];
            p[0] = PROTOCOL_VERSION;
            put_le32(p + 1, 0x12345678u);
            put_le16(p + 5, 0x001F);
            p[7] = MAX_FRAME_BYTES;
            put_le16(p + 8, get_le16(c.payload));
            ep.reply(c.seq, ID_VERSION, p, SIZE_VERSION);
        } else if (c.msg_id == ID_CLEAR) {
            ep.clear_counters();
            ep.ack(c.seq, c.msg_id);
        } else if (c.msg_id == ID_STOP) {
            // no reply at all: the endpoint sends nothing and caches the empty reply
        } else if (c.msg_id == ID_GET_STATUS) {
            uint8_t p[SIZE_STATUS];
            const FrameDecoder &d = ep.decoder;
            p[0] = state_;
            p[1] = ep.last_error;
            put_le32(p + 2, executed);
            put_le32(p + 6, now_ms & 0x7FFFFFFFu);
            put_le32(p + 10, d.bytes_in & 0x7FFFFFFFu);
            put_le32(p + 14, ep.telemetry_seq);
            put_le32(p + 18, c.length);
            put_le32(p + 22, now_ms);
            put_le16(p + 26, sat16(d.counts[RESULT_FRAME]));
            put_le16(p + 28, sat16(d.counts[REJECT_CRC]));
            put_le16(p + 30, sat16(d.rejects() - d.counts[REJECT_CRC]));
            put_le16(p + 32, sat16(ep.nacks_sent));
            put_le16(p + 34, sat16(ep.duplicates));
            put_le16(p + 36, ep.history_size());
            put_le16(p + 38, 0);
            p[40] = 0;
            ep.reply(c.seq, ID_STATUS, p, SIZE_STATUS);
        } else if (c.msg_id == ID_GET_GAINS) {  // the largest reply: a 54-byte frame
            uint8_t p[SIZE_GAINS];
            for (uint8_t i = 0; i < 6; ++i) put_le32(p + 4 * i, (uint32_t)c.seq * 1000u + i + executed);
            p[24] = (uint8_t)(c.seq & 1);
            for (uint8_t i = 0; i < 5; ++i) put_le32(p + 25 + 4 * i, 0x01000000u * i + c.seq);
            ep.reply(c.seq, ID_GAINS, p, SIZE_GAINS);
        } else if (c.msg_id == ID_MOVE && executed % 3 == 0) {
            ep.nack(c.seq, c.msg_id, ERR_BUSY);
        } else {
            ep.ack(c.seq, c.msg_id);
        }
        state_ = (uint8_t)((state_ + c.seq + c.msg_id) % 6);
    }

    static uint16_t sat16(uint32_t v) { return v > 0xFFFF ? 0xFFFF : (uint16_t)v; }
};

// -- the fuzz run ------------------------------------------------------------------
// Decodes everything the endpoint sends: it must be valid frames only.
struct CheckingSink {
    FrameDecoder out;
    uint32_t writes, bad_kind, nacks, telemetry;
    CheckingSink() : writes(0), bad_kind(0), nacks(0), telemetry(0) {}
    void write(const uint8_t *bytes, uint8_t count) {
        if (count > 1) ++writes;  // a frame (a lone 0x00 is the lead zero)
        for (uint8_t i = 0; i < count; ++i) {
            if (out.feed_byte(bytes[i]) != RESULT_FRAME) continue;
            if (out.kind == KIND_COMMAND) ++bad_kind;
            if (out.msg_id == ID_NACK) ++nacks;
            if (out.msg_id == ID_TELEMETRY) ++telemetry;
        }
    }
};

static void fuzz(uint32_t seed, uint32_t chunks) {
    rng_state = seed ? seed : 1;
    StubHandler handler;
    Endpoint<StubHandler> ep(handler);
    CheckingSink sink;
    FrameDecoder shadow;  // the same bytes through a bare decoder
    static uint8_t chunk[256];
    static uint8_t previous[256];
    unsigned previous_n = 0;
    uint32_t zeros = 0, total = 0, mutated = 0, telemetry = 0;
    for (uint32_t c = 0; c < chunks; ++c) {
        unsigned n = 0;
        const uint32_t r = rnd();
        const uint8_t how = (uint8_t)(r & 7);
        if (how <= 2) {  // random bytes, zeros rarer or frequent
            n = (r >> 8) % 90;
            const uint8_t zero_odds = how == 0 ? 4 : 64;
            for (unsigned i = 0; i < n; ++i) {
                const uint32_t b = rnd();
                chunk[i] = (b % zero_odds == 0) ? 0 : (uint8_t)(b >> 8);
            }
        } else if (how <= 5) {  // a valid frame, often mutated
            uint8_t payload[MAX_PAYLOAD_BYTES];
            uint8_t id = (uint8_t)(rnd() % 0x12);
            if (rnd() % 8 == 0) id = (uint8_t)rnd();
            uint8_t size = payload_size(id);
            if (size == 0xFF || rnd() % 10 == 0) size = (uint8_t)(rnd() % (MAX_PAYLOAD_BYTES + 1));
            for (uint8_t i = 0; i < size; ++i) payload[i] = (uint8_t)(rnd() % 3 ? rnd() : 0);
            const uint8_t kind = rnd() % 10 ? KIND_COMMAND : (uint8_t)(rnd() % 5);
            const uint8_t version = rnd() % 20 ? PROTOCOL_VERSION : (uint8_t)rnd();
            n = encode_frame(chunk, kind, (uint8_t)(rnd() % 8), id, payload, size, version,
                             rnd() % 2 == 0);
            const uint8_t mutations = (uint8_t)(how == 3 ? 0 : 1 + rnd() % 3);
            for (uint8_t m = 0; m < mutations && n; ++m) {
                ++mutated;
                const uint32_t op = rnd() % 4;
                const unsigned at = rnd() % n;
                if (op == 0) chunk[at] ^= (uint8_t)(1u << (rnd() % 8));
                else if (op == 1) n = at;  // truncate
                else if (op == 2) { memmove(chunk + at, chunk + at + 1, n - at - 1); --n; }
                else if (n < 200) { memmove(chunk + at + 1, chunk + at, n - at); chunk[at] = (uint8_t)rnd(); ++n; }
            }
        } else if (how == 6) {  // the previous chunk again (a retransmit)
            n = previous_n;
            memcpy(chunk, previous, n);
        } else {  // garbage under a well-formed trailer, an oversized run, or telemetry
            if ((r & 0x300) == 0x300) {
                n = 5 + (r >> 10) % (MAX_COBS_BYTES - 4);
                for (unsigned i = 0; i < n; ++i) chunk[i] = (uint8_t)(1 + rnd() % 255);
                if (rnd() % 2) { chunk[1] = PROTOCOL_VERSION; chunk[2] = KIND_COMMAND; }
                const uint16_t crc = crc16(chunk, (uint16_t)n);
                chunk[n++] = (uint8_t)(0x80 | (crc & 0x7F));
                chunk[n++] = (uint8_t)(0x80 | ((crc >> 7) & 0x7F));
                chunk[n++] = (uint8_t)(0x80 | (crc >> 14));
                chunk[n++] = 0;
            } else if (r & 0x100) {
                n = 62 + (r >> 9) % 100;
                for (unsigned i = 0; i < n; ++i) chunk[i] = (uint8_t)(1 + rnd() % 255);
                chunk[n - 1] = 0;
            } else {
                uint8_t payload[SIZE_TELEMETRY];
                for (uint8_t i = 0; i < SIZE_TELEMETRY; ++i) payload[i] = (uint8_t)rnd();
                ep.telemetry(payload, SIZE_TELEMETRY, sink);
                ++telemetry;
            }
        }
        for (unsigned i = 0; i < n; ++i) {
            if (!chunk[i]) ++zeros;
            shadow.feed_byte(chunk[i]);
        }
        ep.receive(chunk, (uint16_t)n, c, sink);
        total += n;
        memcpy(previous, chunk, n);
        previous_n = n;
    }
    uint32_t shadow_sum = 0;
    for (uint8_t i = 0; i < N_RESULTS; ++i) shadow_sum += shadow.counts[i];
    // Every frame written decodes but the NACKs *protocol version*, which go
    // out in the other host's version (and so are version rejects here).
    const uint32_t version_nacks = sink.out.counts[REJECT_VERSION];
    const bool ok = shadow_sum == zeros && ep.decoder.bytes_in == total
                    && sink.out.rejects() == version_nacks
                    && sink.out.frames() + version_nacks == sink.writes
                    && sink.bad_kind == 0 && sink.telemetry == telemetry;
    printf("Z %s chunks %u bytes %u zeros %u mutated %u telemetry %u frames %u rejects %u "
           "frames_out %u nacks_out %u executed %u\n",
           ok ? "OK" : "FAIL", chunks, total, zeros, mutated, telemetry, shadow.frames(),
           shadow.rejects(), sink.writes, sink.nacks, handler.executed);
    printf("ZC");
    for (uint8_t i = 0; i < N_RESULTS; ++i) printf(" %u", shadow.counts[i]);
    printf("\n");
}

int main() {
    static char line[4 * MAX_BYTES];
    static uint8_t a[MAX_BYTES], b[MAX_BYTES + 8];
    StubHandler *handler = new StubHandler();  // host test only: the core itself allocates nothing
    Endpoint<StubHandler> *ep = new Endpoint<StubHandler>(*handler);
    while (fgets(line, sizeof line, stdin)) {
        const char op = line[0];
        if (op == 'C') {
            const int n = unhex(field(line, 1), a);
            uint16_t bitwise = 0xFFFF;  // docs/protocol.md §2.2
            for (int i = 0; i < n; ++i) {
                bitwise ^= a[i];
                for (int k = 0; k < 8; ++k) bitwise = (bitwise & 1) ? (uint16_t)((bitwise >> 1) ^ 0x8408) : (uint16_t)(bitwise >> 1);
            }
            bitwise ^= 0xFFFF;
            printf("C %u %u\n", crc16(a, (uint16_t)n), bitwise);
        } else if (op == 'E') {
            const int n = unhex(field(line, 1), a);
            const uint16_t m = cobs_encode_into(b, a, (uint16_t)n);
            printf("E "); print_hex(b, m); printf("\n");
        } else if (op == 'D') {
            const int n = unhex(field(line, 1), a);
            const int16_t m = cobs_decode_into(b, a, (uint16_t)n);
            printf("D ");
            if (m < 0) printf("-1"); else print_hex(b, (unsigned)m);
            printf("\n");
        } else if (op == 'F') {
            const unsigned version = (unsigned)atoi(field(line, 1)), kind = (unsigned)atoi(field(line, 2));
            const unsigned seq = (unsigned)atoi(field(line, 3)), id = (unsigned)atoi(field(line, 4));
            const int n = unhex(field(line, 5), a);
            const bool lead = atoi(field(line, 6)) != 0;
            uint8_t out[MAX_FRAME_BYTES + 1];
            const uint8_t m = encode_frame(out, (uint8_t)kind, (uint8_t)seq, (uint8_t)id, a, (uint8_t)n,
                                           (uint8_t)version, lead);
            printf("F "); print_hex(out, m); printf("\n");
        } else if (op == 'S') {
            const int n = unhex(field(line, 1), a);
            FrameDecoder d;
            for (int i = 0; i < n; ++i) {
                if (d.feed_byte(a[i]) == RESULT_FRAME) {
                    printf("S %u %u %u %u ", d.kind, d.seq, d.msg_id, d.version);
                    print_hex(d.payload(), d.payload_length);
                    printf("\n");
                }
            }
            printf("N");
            for (uint8_t i = 0; i < N_RESULTS; ++i) printf(" %u", d.counts[i]);
            printf(" %u\n", d.bytes_in);
        } else if (op == 'R') {
            const unsigned id = (unsigned)atoi(field(line, 1));
            unhex(field(line, 2), a);
            printf("R %d\n", first_out_of_range((uint8_t)id, a));
        } else if (op == 'P') {
            delete ep;
            delete handler;
            handler = new StubHandler();
            ep = new Endpoint<StubHandler>(*handler, (uint32_t)strtoul(field(line, 1), 0, 10));
            printf("P\n");
        } else if (op == 'X' || op == 'T') {
            BufferSink sink;
            if (op == 'X') {
                const uint32_t now = (uint32_t)strtoul(field(line, 1), 0, 10);
                const int n = unhex(field(line, 2), a);
                ep->receive(a, (uint16_t)n, now, sink);
            } else {
                const int n = unhex(field(line, 1), a);
                ep->telemetry(a, (uint8_t)n, sink);
            }
            printf("O "); print_hex(sink.data, sink.n); printf("\n");
        } else if (op == 'Q') {
            printf("Q");
            for (uint8_t i = 0; i < N_RESULTS; ++i) printf(" %u", ep->decoder.counts[i]);
            printf(" %u %u %u %u %u %u %u\n", ep->nacks_sent, ep->duplicates, ep->last_error,
                   ep->telemetry_seq, ep->history_size(), ep->lead_zero ? 1 : 0, ep->last_rx_ms);
        } else if (op == 'Z') {
            fuzz((uint32_t)strtoul(field(line, 1), 0, 10), (uint32_t)strtoul(field(line, 2), 0, 10));
        }
        fflush(stdout);
    }
    delete ep;
    delete handler;
    return 0;
}
