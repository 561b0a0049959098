// The marker pins (hal/pins.h): TICK high from the start of a loop pass (its
// wake-up) to the end of its motors' write, CONTROL telling whether that pass
// ran the brain: a TICK pulse with CONTROL is a control tick, what must end
// within 8,000 cycles (5 % of the period) of the clock's interrupt. The
// telemetry frame a pass may send comes after TICK falls. Two single-cycle
// port writes each, so they add ~8 cycles to a pass.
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
