// What the first code after reset (hal/reset.cpp, in .init3) leaves behind.
#ifndef ALEX_HAL_RESET_H
#define ALEX_HAL_RESET_H
#include <stdint.h>

namespace alex_hal {
// MCUSR as it was at this reset (PORF, EXTRF, BORF, WDRF bits of <avr/io.h>).
// A bootloader may have cleared it first (optiboot does, and hands it on in
// r2), so after an upload or the reset button it can read 0.
extern uint8_t reset_flags;
}
#endif
