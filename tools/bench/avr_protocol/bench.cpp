// AVR cycle benchmark and replay of the protocol core (firmware_arduino/alex/
// src/frame.h, endpoint.h) on an ATmega328P in simavr. bench_data.h (made by
// tools/bench/avr_protocol.py from tests/vectors/protocol_*.json) holds a
// byte stream (every golden frame, then every decoder stream) and the golden
// frames' fields for the encoder.
// Timed with Timer1 at clk/1, the empty measurement's cost subtracted:
//   "D d cycles"  one FrameDecoder::feed_byte (d 1: a delimiter, which checks the chunk)
//   "R d cycles"  one Endpoint::receive_byte over the command frames (d 1: it
//                 also answers: ACK or NACK, encoded and handed to the sink)
//   "F cycles"    one encode_frame of a golden frame
// and hashes of what came out: "H decoded hash", "W wire hash", "O reply hash",
// "N counts..." (the decoder's per-result counts). simavr prints the UART and
// quits at the final sleep.
#include <avr/io.h>
#include <avr/interrupt.h>
#include <avr/sleep.h>
#include "../../../firmware_arduino/alex/src/endpoint.h"
#include "bench_data.h"
#include "avr_uart.h"

using namespace alex_uno;

static void line(char tag, uint32_t a) { put(tag); put(' '); put_u32(a); put('\n'); }
static void line2(char tag, uint32_t a, uint32_t b) {
    put(tag); put(' '); put_u32(a); put(' '); put_u32(b); put('\n');
}
static uint32_t mix(uint32_t h, uint32_t v) { return h * 31u + v; }

// ACKs a command whose fields are in range, else NACKs the first field out of range.
struct BenchHandler {
    uint8_t state() const { return STATE_IDLE; }
    template <class E>
    void handle_command(E &ep, const Command &c, uint32_t) {
        const int8_t bad = first_out_of_range(c.msg_id, c.payload);
        if (bad >= 0) ep.nack(c.seq, c.msg_id, ERR_OUT_OF_RANGE, (uint8_t)bad);
        else ep.ack(c.seq, c.msg_id);
    }
};
// Copies what the endpoint sends (hashed after the timed call, not in it).
struct CopySink {
    uint8_t data[2 * MAX_FRAME_BYTES + 2];
    uint8_t n;
    void write(const uint8_t *bytes, uint8_t count) {
        for (uint8_t i = 0; i < count && n < sizeof data; ++i) data[n++] = bytes[i];
    }
};

static FrameDecoder decoder;
static BenchHandler handler;
static Endpoint<BenchHandler> endpoint(handler);
static CopySink sink;

__attribute__((noinline)) uint8_t feed(uint8_t byte) { return decoder.feed_byte(byte); }
__attribute__((noinline)) void receive(uint8_t byte) { endpoint.receive_byte(byte, 0, sink); }
__attribute__((noinline)) uint8_t encode(uint8_t *out, uint8_t kind, uint8_t seq, uint8_t id,
                                         const uint8_t *payload, uint8_t size, uint8_t version) {
    return encode_frame(out, kind, seq, id, payload, size, version);
}

int main() {
    uart_init();
    TCCR1A = 0;
    TCCR1B = _BV(CS10);
    cli();
    uint16_t t0 = TCNT1;
    uint16_t t1 = TCNT1;
    const uint16_t empty = t1 - t0;
    // 1. the decoder over the whole stream
    uint32_t decoded = 0;
    for (uint16_t k = 0; k < STREAM_BYTES; ++k) {
        const uint8_t byte = pgm_read_byte(&STREAM[k]);
        t0 = TCNT1;
        const uint8_t result = feed(byte);
        t1 = TCNT1;
        line2('D', byte == 0, (uint16_t)(t1 - t0 - empty));
        if (result == RESULT_FRAME) {
            decoded = mix(decoded, decoder.kind);
            decoded = mix(decoded, decoder.seq);
            decoded = mix(decoded, decoder.msg_id);
            decoded = mix(decoded, decoder.version);
            decoded = mix(decoded, decoder.payload_length);
            for (uint8_t i = 0; i < decoder.payload_length; ++i) decoded = mix(decoded, decoder.payload()[i]);
        }
    }
    line('H', decoded);
    put('N');
    for (uint8_t i = 0; i < N_RESULTS; ++i) { put(' '); put_u32(decoder.counts[i]); }
    put('\n');
    // 2. the encoder over every golden frame
    uint32_t wire = 0;
    uint16_t at = 0;
    for (uint8_t f = 0; f < N_FRAMES; ++f) {
        uint8_t head[5];
        for (uint8_t i = 0; i < 5; ++i) head[i] = pgm_read_byte(&FRAMES[at + i]);
        uint8_t payload[MAX_PAYLOAD_BYTES];
        for (uint8_t i = 0; i < head[4]; ++i) payload[i] = pgm_read_byte(&FRAMES[at + 5 + i]);
        at = (uint16_t)(at + 5 + head[4]);
        uint8_t out[MAX_FRAME_BYTES + 1];
        t0 = TCNT1;
        const uint8_t n = encode(out, head[1], head[2], head[3], payload, head[4], head[0]);
        t1 = TCNT1;
        line('F', (uint16_t)(t1 - t0 - empty));
        for (uint8_t i = 0; i < n; ++i) wire = mix(wire, out[i]);
    }
    line('W', wire);
    // 3. the endpoint over the command frames (with retransmits: each is sent twice)
    uint32_t replies = 0;
    for (uint16_t k = 0; k < COMMANDS_BYTES; ++k) {
        const uint8_t byte = pgm_read_byte(&COMMANDS[k]);
        t0 = TCNT1;
        receive(byte);
        t1 = TCNT1;
        line2('R', byte == 0, (uint16_t)(t1 - t0 - empty));
        for (uint8_t i = 0; i < sink.n; ++i) replies = mix(replies, sink.data[i]);
        sink.n = 0;
    }
    line('O', replies);
    put('E'); put('\n');
    while (!(UCSR0A & _BV(TXC0))) {}
    sleep_enable();
    sleep_cpu();
    return 0;
}
