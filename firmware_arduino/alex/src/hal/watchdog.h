// The AVR hardware watchdog: a loop pass that hangs for WATCHDOG_TIMEOUT
// resets the board, and the reset code (hal/reset.cpp) then stops the motors
// before anything else runs.
//
// WDTO_120MS: 16K cycles of the watchdog's own 128 kHz oscillator, 128 ms
// nominal (it varies with voltage and temperature). A pass normally takes
// well under 1 ms, but one legitimate pass is long: SET_PARAMS, whose brain
// reconfiguration measured 68 ms in simavr (2026-12-17), and which the 64 ms
// of WDTO_60MS turned into a reset. An EEPROM write (3.4 ms a byte) feeds the
// watchdog byte by byte (hal/storage.cpp). Go back to WDTO_60MS once the
// longest pass is well under 30 ms.
#ifndef ALEX_HAL_WATCHDOG_H
#define ALEX_HAL_WATCHDOG_H
#include <avr/wdt.h>

namespace alex_hal {

static const uint8_t WATCHDOG_TIMEOUT = WDTO_120MS;

static inline void watchdog_start() { wdt_enable(WATCHDOG_TIMEOUT); }
static inline void watchdog_feed() { wdt_reset(); }

}  // namespace alex_hal
#endif
