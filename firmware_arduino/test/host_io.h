// What the host drivers of the firmware's cores share: a sink that keeps the
// bytes written to it, hex in and out of the line protocol the pytest modules
// speak, and a seeded xorshift32 for the fuzz runs. Host only (stdio).
#ifndef ALEX_TEST_HOST_IO_H
#define ALEX_TEST_HOST_IO_H
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const unsigned MAX_BYTES = 8192;

struct BufferSink {
    uint8_t data[MAX_BYTES];
    unsigned n;
    BufferSink() : n(0) {}
    void write(const uint8_t *bytes, uint8_t count) {
        if (n + count > MAX_BYTES) { printf("SINK OVERFLOW\n"); exit(2); }
        memcpy(data + n, bytes, count);
        n += count;
    }
};

static int unhex(const char *text, uint8_t *out) {
    if (text[0] == '-') return 0;
    int n = 0;
    while (text[0] && text[1] && text[0] != ' ' && text[0] != '\n') {
        unsigned v;
        if (sscanf(text, "%2x", &v) != 1) break;
        out[n++] = (uint8_t)v;
        text += 2;
    }
    return n;
}

static void print_hex(const uint8_t *data, unsigned n) {
    if (!n) { printf("-"); return; }
    for (unsigned i = 0; i < n; ++i) printf("%02x", data[i]);
}

static const char *field(const char *line, int index) {  // the index-th space-separated word
    const char *p = line;
    for (int i = 0; i < index; ++i) {
        p = strchr(p, ' ');
        if (!p) return "-";
        while (*p == ' ') ++p;
    }
    return p;
}

static uint32_t rng_state;
static uint32_t rnd() {  // xorshift32
    uint32_t x = rng_state;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    return rng_state = x;
}

#endif
