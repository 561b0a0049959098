// uno_sim test program: a marker pulse around a loop of known length.
// PB0 high, 200 turns of "dec; brne", PB0 low, a short gap, forever.
// From the start of `sbi` to the start of `cbi`: sbi 2 + ldi 1 + 200 * 3 - 1
// (the last brne falls through in 1 cycle) = 602 cycles. A whole period adds
// cbi 2, ldi 1 + 50 * 3 - 1 and rjmp 2 = 154, so 756 cycles.
#include <avr/io.h>

int main(void) {
    DDRB = _BV(PB0);
    __asm__ volatile(
        "1:\n\t"
        "sbi %[port], 0\n\t"
        "ldi r24, 200\n\t"
        "2: dec r24\n\t"
        "brne 2b\n\t"
        "cbi %[port], 0\n\t"
        "ldi r24, 50\n\t"
        "3: dec r24\n\t"
        "brne 3b\n\t"
        "rjmp 1b\n\t"
        :
        : [port] "I"(_SFR_IO_ADDR(PORTB))
        : "r24");
    return 0;
}
