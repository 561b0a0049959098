// Idle sleep between loop passes: the CPU stops, the timers and the UART run,
// and the next interrupt (at the latest the clock's, 1 ms later) resumes the
// loop. Saves power and makes a pass start right after an event.
//
// Without a race: an interrupt that fires during a pass (the clock's
// millisecond, a received byte) must not be slept through, or its work waits
// for the next interrupt, up to 1 ms (a control tick that late). So the
// check that there is nothing to do and the sleep are one step: interrupts
// off, the check, then sleep_enable(); sei(); sleep_cpu(). The AVR runs the
// instruction after sei before any interrupt, so an interrupt pending at sei
// wakes the sleep_cpu at once instead of being taken before it.
#ifndef ALEX_HAL_SLEEP_H
#define ALEX_HAL_SLEEP_H
#include <avr/interrupt.h>
#include <avr/sleep.h>

namespace alex_hal {

// Sleeps until work_pending(), called with interrupts off, says an event has
// come since the pass looked; returns with interrupts on. An interrupt that
// leaves no work (a byte sent, one received while commands wait) sends the
// CPU back to sleep at once instead of running a pass: a pass begun just
// before the clock's millisecond would make that millisecond's control tick
// start late.
template <class Pending>
static inline void idle_until_interrupt(Pending work_pending) {
    set_sleep_mode(SLEEP_MODE_IDLE);
    cli();
    while (!work_pending()) {
        sleep_enable();
        sei();
        sleep_cpu();
        sleep_disable();
        cli();
    }
    sei();
}

}  // namespace alex_hal
#endif
