// ALEX's Arduino Uno firmware: the hardware layer (src/hal/) around the robot
// (src/robot.h, the C++ port of shared/drive/robot.py and its drive brain).
//
// Each loop pass: feed the watchdog, hand the received bytes to the robot,
// run its control() with the encoder counts (the brain runs when its 10 ms
// period is due), put its PWMs on the motors, then its telemetry() (a frame
// when one is due); in a pass that runs the brain the received bytes wait
// until after the motors' write, then sleep until the next interrupt (at most 1 ms: the
// clock's) unless one came during the pass. The TICK marker spans the pass
// to the motors' write (hal/markers.h): the control tick, which telemetry's
// framing stays out of. No delay(), String, float or printf.
//
// What runs at reset, in order: hal/reset.cpp (.init3: motor inputs low,
// drivers asleep, watchdog off), the C++ constructors (the robot), main().
// The sketch has its own main(): the Arduino core's would first call init(),
// which starts Timer0's millis() interrupt and the ADC, neither used here
// (272 B of flash and 9 B of RAM). docs/firmware.md: wiring, timers, safety,
// how to build and flash.
#include <avr/interrupt.h>
#include "src/hal/clock.h"
#include "src/hal/encoders.h"
#include "src/hal/markers.h"
#include "src/hal/motors.h"
#include "src/hal/sleep.h"
#include "src/hal/uart.h"
#include "src/hal/watchdog.h"
#include "src/robot.h"

using namespace alex_hal;

static alex_uno::Robot robot;
static UartSink uart_sink;

void setup() {
    motors_init();
    markers_init();
    encoders_init();
    clock_init();
    uart_init();
    sei();
    // No robot.power_on() here: the robot's constructor already did the
    // same for boot_ms = 0, where the clock starts, and it costs ~9 ms (the
    // brain's configuration, once).
    watchdog_start();
}

// The received bytes to the robot. A full ring is at most two runs of bytes
// (before and after its wrap); what arrives meanwhile waits for the next pass.
static void receive(uint32_t now_ms) {
    for (uint8_t run = 0; run < 2; ++run) {
        const uint8_t *received;
        const uint8_t n = uart_peek(received);
        if (!n) break;
        robot.receive(received, n, now_ms, uart_sink);
        uart_consume(n);
    }
}

void loop() {
    marker_tick_begin();
    watchdog_feed();
    const uint32_t now_ms = clock_ms();
    // In a pass that runs the brain, commands wait until after the motors'
    // write: none makes the control tick late (a pass wakes on each byte, so
    // only bytes that came in the last cycles before it are there then).
    const bool control_due = robot.control_due(now_ms);
    if (!control_due) receive(now_ms);
    int32_t left_ticks;
    int32_t right_ticks;
    encoders_read(left_ticks, right_ticks);
    robot.control(now_ms, left_ticks, right_ticks);
    motors_write(robot.left_pwm(), robot.right_pwm());
    marker_tick_end(robot.ticked());
    robot.after_control();
    if (control_due) receive(now_ms);
    robot.telemetry(now_ms, uart_tx_room(), uart_sink);
    // Sleep only if no millisecond and no byte came during the pass.
    idle_until_interrupt([now_ms]() { return clock_ms_interrupts_off() != now_ms || uart_rx_pending(); });
}

int main() {
    setup();
    for (;;) loop();
}
