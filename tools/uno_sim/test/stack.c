// uno_sim test program: a known stack use. deep() fills a 400-byte local
// array with zeros (never the paint pattern), then main sleeps with
// interrupts off, which ends the run.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>

volatile uint8_t sink;

__attribute__((noinline)) static void deep(void) {
    volatile uint8_t buffer[400];
    for (uint16_t i = 0; i < sizeof buffer; ++i) buffer[i] = 0;
    sink = buffer[17];
}

int main(void) {
    deep();
    cli();
    sleep_enable();
    sleep_cpu();
    return 0;
}
