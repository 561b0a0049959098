// The wheel encoders: every edge of channel A interrupts (INT0 left, INT1
// right) and the ISR counts up or down from channel B (hal/pins.h). The counts
// are raw and cumulative; the robot takes its zero at its first tick.
#ifndef ALEX_HAL_ENCODERS_H
#define ALEX_HAL_ENCODERS_H
#include <stdint.h>

namespace alex_hal {

void encoders_init();
// Both counts from one instant: the two 32-bit copies are made with
// interrupts off, so no ISR can change a count half-way through its copy.
void encoders_read(int32_t &left_ticks, int32_t &right_ticks);

}  // namespace alex_hal
#endif
