// The marker pins (hal/pins.h): TICK high during robot.tick(), CONTROL telling
// whether that tick ran the brain. Two single-cycle port writes each, so they
// add ~8 cycles to a pass.
#ifndef ALEX_HAL_MARKERS_H
#define ALEX_HAL_MARKERS_H
#include <avr/io.h>
#include "pins.h"

namespace alex_hal {

static inline void markers_init() {
    PORTC &= (uint8_t)~(_BV(MARKER_TICK_BIT) | _BV(MARKER_CONTROL_BIT));
    DDRC |= _BV(MARKER_TICK_BIT) | _BV(MARKER_CONTROL_BIT);
}

static inline void marker_tick_begin() {
    PORTC &= (uint8_t)~_BV(MARKER_CONTROL_BIT);
    PORTC |= _BV(MARKER_TICK_BIT);
}

static inline void marker_tick_end(bool control_tick) {
    if (control_tick) PORTC |= _BV(MARKER_CONTROL_BIT);
    PORTC &= (uint8_t)~_BV(MARKER_TICK_BIT);
}

}  // namespace alex_hal
#endif
