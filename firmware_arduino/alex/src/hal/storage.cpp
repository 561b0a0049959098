// storage_read / storage_write (../storage.h) on the ATmega328P's 1 KB EEPROM.
#include <avr/eeprom.h>
#include <avr/wdt.h>
#include "../storage.h"

void storage_read(uint16_t address, uint8_t *data, uint8_t n) {
    eeprom_read_block(data, (const void *)address, n);
}

// Byte by byte so the watchdog is fed between writes: a changed byte takes
// 3.4 ms, so a whole block could outlast the watchdog's timeout. An unchanged
// byte is not rewritten (eeprom_update_byte), which spares the cells' 100,000
// write cycles.
void storage_write(uint16_t address, const uint8_t *data, uint8_t n) {
    for (uint8_t i = 0; i < n; ++i) {
        wdt_reset();
        eeprom_update_byte((uint8_t *)(address + i), data[i]);
    }
    eeprom_busy_wait();
}
