// The AVR hardware watchdog: a loop pass that hangs for WATCHDOG_TIMEOUT
// resets the board, and the reset code (hal/reset.cpp) then stops the motors
// before anything else runs.
//
// WDTO_60MS: 8K cycles of the watchdog's own 128 kHz oscillator, 64 ms
// nominal (it varies with voltage and temperature), six control periods. A
// pass normally takes well under 1 ms; the longest legitimate one measured is
// SET_PARAMS, whose brain reconfiguration takes 17.4 ms (simavr, 2026-12-17;
// it took 68 ms before the brain's configuration was made faster, and then
// reset the board: tests/test_firmware_hal_sim.py now checks that every
// command leaves a quarter of the timeout spare). An EEPROM write (3.4 ms a
// byte) feeds the watchdog byte by byte (hal/storage.cpp).
#ifndef ALEX_HAL_WATCHDOG_H
#define ALEX_HAL_WATCHDOG_H
#include <avr/wdt.h>

namespace alex_hal {

static const uint8_t WATCHDOG_TIMEOUT = WDTO_60MS;

static inline void watchdog_start() { wdt_enable(WATCHDOG_TIMEOUT); }
static inline void watchdog_feed() { wdt_reset(); }

}  // namespace alex_hal
#endif
