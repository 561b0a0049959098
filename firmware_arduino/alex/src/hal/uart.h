// The UART at 115200 8N1 with interrupt-driven rings of 64 bytes (63 usable),
// the sizes of the Arduino core's Serial and what the protocol is sized for
// (a whole frame is < 63 bytes). Our own driver rather than Serial: it drops
// the Print/Stream classes and their vtables (docs/firmware.md has the
// measured difference).
//
// RX: a byte that arrives while the ring is full is dropped, as Serial does;
// the loop drains the ring every pass (at most ~1 ms apart, the clock's
// interrupt wakes it), far inside the 5.4 ms a full ring takes to fill.
#ifndef ALEX_HAL_UART_H
#define ALEX_HAL_UART_H
#include <stdint.h>

namespace alex_hal {

static const uint8_t UART_RING_BYTES = 64;  // a power of two: indices wrap by masking
static const uint8_t UART_RING_CAPACITY = UART_RING_BYTES - 1;

void uart_init();
// The oldest received bytes, in place: points data at them and returns how
// many lie contiguous in the ring (0: none). They stay valid, and the ISR
// does not touch them, until uart_consume() gives them back; so the robot
// reads them where they are, without a copy on the stack.
uint8_t uart_peek(const uint8_t *&data);
void uart_consume(uint8_t n);
// Whether received bytes wait in the ring (one byte compare: safe with
// interrupts off or on).
bool uart_rx_pending();
// Free bytes in the TX ring: what can be written without waiting.
uint8_t uart_tx_room();
// Queues n bytes; waits for room while the ring is full. The wait is bounded
// by the line (87 us a byte); with interrupts off it sends by polling instead.
// With interrupts on it calls uart_while_waiting() as it waits.
void uart_write(const uint8_t *data, uint8_t n);
// What the program does while a write waits for room (the sketch: a control
// tick that comes due, alex.ino). A weak default does nothing.
void uart_while_waiting();

// The robot's sink: write(data, n).
struct UartSink {
    void write(const uint8_t *data, uint8_t n) { uart_write(data, n); }
};

}  // namespace alex_hal
#endif
