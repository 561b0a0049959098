// Idle sleep between loop passes: the CPU stops, the timers and the UART run,
// and the next interrupt (at the latest the clock's, 1 ms later) resumes the
// loop. Saves power and makes a pass start right after an event.
#ifndef ALEX_HAL_SLEEP_H
#define ALEX_HAL_SLEEP_H
#include <avr/sleep.h>

namespace alex_hal {

static inline void idle_until_interrupt() {
    set_sleep_mode(SLEEP_MODE_IDLE);
    sleep_mode();
}

}  // namespace alex_hal
#endif
