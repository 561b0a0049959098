// The EEPROM, as the hardware-free cores see it: two free functions that the
// hardware layer implements (on the Uno over avr-libc's <avr/eeprom.h>; in
// the host tests over an array). settings_store.h is their only user.
//
//   storage_read(address, data, n)   copies n bytes from EEPROM address..address+n-1
//   storage_write(address, data, n)  stores n bytes there; returns once they are
//                                    written (the next read sees them)
//
// On the AVR an EEPROM byte write takes about 3.4 ms (3.3 ms typical in the
// ATmega328P datasheet) and busy-waits with interrupts on, so the UART keeps
// receiving; implement storage_write with eeprom_update_block(), which skips
// bytes that already hold their value (faster, and less wear: the cells
// endure about 100,000 writes). A caller never writes during a motion (SAVE
// is refused then). Addresses stay below EEPROM_BYTES (settings_layout.h).
#ifndef ALEX_STORAGE_H
#define ALEX_STORAGE_H
#include <stdint.h>

void storage_read(uint16_t address, uint8_t *data, uint8_t n);
void storage_write(uint16_t address, const uint8_t *data, uint8_t n);

#endif
