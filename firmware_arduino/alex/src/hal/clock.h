// The millisecond clock: Timer2 in CTC mode interrupts every 1.000 ms exactly
// (16 MHz / 64 / 250), and the ISR counts. The robot's time (now_ms) and its
// control period are counted on it. Wraps after 49.7 days; the robot compares
// times by difference, so the wrap is harmless.
#ifndef ALEX_HAL_CLOCK_H
#define ALEX_HAL_CLOCK_H
#include <stdint.h>

namespace alex_hal {

void clock_init();
uint32_t clock_ms();  // read atomically
// The same with interrupts already off (hal/sleep.h's check before sleeping).
uint32_t clock_ms_interrupts_off();

}  // namespace alex_hal
#endif
