// uno_sim test program: UART0 at 115200 (U2X, UBRR 16). Sends "UNO\n" at boot,
// then answers every byte with byte ^ 0x20, polling the flags.
#include <avr/io.h>

static void put(uint8_t c) {
    while (!(UCSR0A & _BV(UDRE0))) {}
    UDR0 = c;
}

int main(void) {
    UCSR0A = _BV(U2X0);
    UBRR0H = 0;
    UBRR0L = 16;
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
    UCSR0B = _BV(RXEN0) | _BV(TXEN0);
    put('U'); put('N'); put('O'); put('\n');
    for (;;) {
        while (!(UCSR0A & _BV(RXC0))) {}
        put((uint8_t)(UDR0 ^ 0x20));
    }
    return 0;
}
