// uno_sim test program: pins and timer registers.
// Sets the three timers' PWM registers to known values, then toggles PB5
// (Arduino D13) by writing PINB once per pass of a 240-turn loop that copies
// PD3's input level to PB4 (Arduino D12).
#include <avr/io.h>

int main(void) {
    TCCR0A = _BV(COM0A1) | _BV(COM0B1) | _BV(WGM01) | _BV(WGM00);
    TCCR0B = _BV(CS01) | _BV(CS00);
    OCR0A = 0x40;
    OCR0B = 0xC8;
    TCCR1A = _BV(COM1A1) | _BV(WGM11);
    TCCR1B = _BV(WGM13) | _BV(WGM12) | _BV(CS10);
    ICR1 = 799;
    OCR1A = 0x1234;
    OCR1B = 0x0321;
    TCCR2A = _BV(COM2B1) | _BV(WGM20);
    TCCR2B = _BV(CS22);
    OCR2A = 0x11;
    OCR2B = 0x77;
    DDRB = _BV(PB5) | _BV(PB4);
    for (;;) {
        PINB = _BV(PB5);
        for (uint16_t i = 0; i < 240; ++i) {
            if (PIND & _BV(PD3)) PORTB |= _BV(PB4);
            else PORTB &= (uint8_t)~_BV(PB4);
        }
    }
    return 0;
}
