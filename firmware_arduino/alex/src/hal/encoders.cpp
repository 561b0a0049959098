#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>
#include "encoders.h"
#include "pins.h"

namespace alex_hal {

static volatile int32_t left_count;
static volatile int32_t right_count;

void encoders_init() {
    const uint8_t inputs = _BV(LEFT_A_BIT) | _BV(LEFT_B_BIT) | _BV(RIGHT_A_BIT) | _BV(RIGHT_B_BIT);
    DDRD &= (uint8_t)~inputs;
    PORTD |= inputs;                 // pull-ups: hall encoders have open-collector outputs
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        left_count = 0;
        right_count = 0;
    }
    EICRA = _BV(ISC10) | _BV(ISC00); // any logical change of INT1 and INT0
    EIFR = _BV(INTF1) | _BV(INTF0);  // forget edges seen before the counts were set
    EIMSK = _BV(INT1) | _BV(INT0);
}

void encoders_read(int32_t &left_ticks, int32_t &right_ticks) {
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
        left_ticks = left_count;
        right_ticks = right_count;
    }
}

// +1 when A and B differ after an edge of A (A leads B), -1 when equal.
static inline bool forward_step(uint8_t pins, uint8_t a_bit, uint8_t b_bit, bool reversed) {
    const bool a = (pins >> a_bit) & 1;
    const bool b = (pins >> b_bit) & 1;
    return (a != b) != reversed;
}

}  // namespace alex_hal

ISR(INT0_vect) {
    using namespace alex_hal;
    if (forward_step(PIND, LEFT_A_BIT, LEFT_B_BIT, LEFT_ENCODER_REVERSED)) left_count = left_count + 1;
    else left_count = left_count - 1;
}

ISR(INT1_vect) {
    using namespace alex_hal;
    if (forward_step(PIND, RIGHT_A_BIT, RIGHT_B_BIT, RIGHT_ENCODER_REVERSED)) right_count = right_count + 1;
    else right_count = right_count - 1;
}
