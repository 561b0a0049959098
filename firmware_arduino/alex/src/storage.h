// Persistent storage for the robot's saved gains and parameters: the EEPROM on
// the Uno (hal/storage.cpp), a RAM array in the host tests. Byte addresses from
// 0; the caller owns the layout and its CRC.
#ifndef ALEX_STORAGE_H
#define ALEX_STORAGE_H
#include <stdint.h>

void storage_read(uint16_t address, uint8_t *data, uint8_t n);
void storage_write(uint16_t address, const uint8_t *data, uint8_t n);

#endif
