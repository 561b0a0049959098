// UART0 output for the AVR benchmarks in simavr (tools/bench/avr_*/bench.cpp):
// simavr prints each line the program writes. No Arduino core: plain avr-libc.
#ifndef ALEX_BENCH_AVR_UART_H
#define ALEX_BENCH_AVR_UART_H
#include <avr/io.h>
#include <stdint.h>

static void uart_init() {
    UBRR0H = 0;
    UBRR0L = 8;                       // 115200 at 16 MHz (simavr does not care)
    UCSR0B = _BV(TXEN0);
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
}

static void put(char c) {
    while (!(UCSR0A & _BV(UDRE0))) {}
    UDR0 = c;
}

static void put_u32(uint32_t v) {
    char buf[11];
    uint8_t n = 0;
    do { buf[n++] = (char)('0' + v % 10); v /= 10; } while (v);
    while (n) put(buf[--n]);
}

#endif
