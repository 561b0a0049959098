// The AVR hardware watchdog: a loop pass that hangs for WATCHDOG_TIMEOUT
// resets the board, and the reset code (hal/reset.cpp) then stops the motors
// before anything else runs.
//
// WDTO_60MS: 8K cycles of the watchdog's own 128 kHz oscillator, 64 ms
// nominal (it varies with voltage and temperature), about six control periods: a pass normally takes well under
// 1 ms, and the one long operation, an EEPROM write at 3.4 ms per byte, feeds
// the watchdog byte by byte (hal/storage.cpp).
#ifndef ALEX_HAL_WATCHDOG_H
#define ALEX_HAL_WATCHDOG_H
#include <avr/wdt.h>

namespace alex_hal {

static const uint8_t WATCHDOG_TIMEOUT = WDTO_60MS;

static inline void watchdog_start() { wdt_enable(WATCHDOG_TIMEOUT); }
static inline void watchdog_feed() { wdt_reset(); }

}  // namespace alex_hal
#endif
