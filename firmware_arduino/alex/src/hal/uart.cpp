#include <avr/interrupt.h>
#include <avr/io.h>
#include "uart.h"

namespace alex_hal {

static const uint8_t MASK = UART_RING_BYTES - 1;
static_assert((UART_RING_BYTES & MASK) == 0, "the ring size must be a power of two");

// Single producer, single consumer: each index has one writer, and 8-bit
// loads and stores are atomic on the AVR, so neither side needs a lock.
static uint8_t rx_ring[UART_RING_BYTES];
static volatile uint8_t rx_head;   // written by the RX ISR
static volatile uint8_t rx_tail;   // written by uart_consume
static uint8_t tx_ring[UART_RING_BYTES];
static volatile uint8_t tx_head;   // written by uart_write
static volatile uint8_t tx_tail;   // written by the UDRE ISR

void uart_init() {
    UCSR0B = 0;
    rx_head = rx_tail = tx_head = tx_tail = 0;
    // 115200 baud: 16 MHz / (8 * (16 + 1)) = 117647, +2.1 %, as Serial sets it
    // (without U2X the nearest divisor is -3.5 %, outside a receiver's margin).
    UCSR0A = _BV(U2X0);
    UBRR0 = 16;
    UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);                // 8N1
    UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

uint8_t uart_peek(const uint8_t *&data) {
    const uint8_t tail = rx_tail;
    const uint8_t head = rx_head;
    data = &rx_ring[tail];
    // Up to the head, or to the ring's end when the bytes wrap round.
    return (uint8_t)(head >= tail ? head - tail : UART_RING_BYTES - tail);
}

bool uart_rx_pending() { return rx_head != rx_tail; }

void uart_consume(uint8_t n) { rx_tail = (uint8_t)((rx_tail + n) & MASK); }

uint8_t uart_tx_room() {
    return (uint8_t)(UART_RING_CAPACITY - ((uint8_t)(tx_head - tx_tail) & MASK));
}

// One byte from the TX ring into the data register (the UDRE ISR's work).
// Inlined into the ISR: called, it made the ISR save every call-clobbered
// register, ~110 cycles a byte sent where ~50 do (by instruction count), and
// the ISR runs every 87 us while telemetry streams, inside control ticks too.
static inline __attribute__((always_inline)) void send_next() {
    const uint8_t tail = tx_tail;
    if (tail == tx_head) {
        UCSR0B &= (uint8_t)~_BV(UDRIE0);              // ring empty: stop the interrupt
        return;
    }
    UDR0 = tx_ring[tail];
    tx_tail = (uint8_t)((tail + 1) & MASK);
}

__attribute__((weak)) void uart_while_waiting() {}

void uart_write(const uint8_t *data, uint8_t n) {
    for (uint8_t i = 0; i < n; ++i) {
        const uint8_t head = tx_head;
        const uint8_t next = (uint8_t)((head + 1) & MASK);
        while (next == tx_tail) {
            // Full. With interrupts on, the UDRE ISR frees a byte within 87 us.
            // With them off nothing would, so send one by polling.
            if (!(SREG & _BV(SREG_I))) {
                if (UCSR0A & _BV(UDRE0)) send_next();
            } else {
                uart_while_waiting();
            }
        }
        tx_ring[head] = data[i];
        tx_head = next;
        UCSR0B |= _BV(UDRIE0);
    }
}

}  // namespace alex_hal

ISR(USART_RX_vect) {
    using namespace alex_hal;
    const uint8_t byte = UDR0;
    const uint8_t head = rx_head;
    const uint8_t next = (uint8_t)((head + 1) & MASK);
    if (next == rx_tail) return;     // full: dropped (the frame's CRC will show it)
    rx_ring[head] = byte;
    rx_head = next;
}

ISR(USART_UDRE_vect) { alex_hal::send_next(); }
