// Constant tables in flash on the AVR (avr-libc's PROGMEM), plain arrays on the host.
#ifndef ALEX_PROGMEM_H
#define ALEX_PROGMEM_H
#include <stdint.h>
#ifdef __AVR__
#include <avr/pgmspace.h>
#define ALEX_PROGMEM PROGMEM
#define ALEX_READ_BYTE(address) pgm_read_byte(address)
#define ALEX_READ_WORD(address) pgm_read_word(address)
#define ALEX_READ_DWORD(address) pgm_read_dword(address)
#else
#define ALEX_PROGMEM
#define ALEX_READ_BYTE(address) (*(const uint8_t *)(address))
#define ALEX_READ_WORD(address) (*(const uint16_t *)(address))
#define ALEX_READ_DWORD(address) (*(const uint32_t *)(address))
#endif
#endif
