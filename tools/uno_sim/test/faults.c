// uno_sim test program: how a run ends. The host writes `mode` (in .noinit,
// which the C runtime leaves alone) before the first run:
//   0  sleep with interrupts off (nothing can wake it: "sleeping")
//   1  jump past the end of the flash ("crashed")
//   2  hang with the watchdog on (15 ms): it resets the AVR, again and again;
//      `boots` counts the starts
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>

volatile uint8_t mode __attribute__((section(".noinit")));
volatile uint8_t boots __attribute__((section(".noinit")));

int main(void) {
    MCUSR = 0;
    wdt_disable();
    boots++;
    if (mode == 1) {
        void (*nowhere)(void) = (void (*)(void))0x3FFF;   // word address: byte 0x7FFE
        nowhere();
    } else if (mode == 2) {
        wdt_enable(WDTO_15MS);
        for (;;) {}
    }
    cli();
    sleep_enable();
    sleep_cpu();
    return 0;
}
