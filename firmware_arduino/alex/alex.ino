// ALEX's Arduino Uno firmware: the hardware layer (src/hal/) around the robot
// (src/robot.h, the C++ port of shared/drive/robot.py and its drive brain).
//
// Each loop pass: feed the watchdog, run the robot's control() with the
// encoder counts (the brain runs when its 10 ms period is due, and the link
// watchdog), put its PWMs on the motors, then what the brain deferred to
// after them (the pose, a GOTO's next leg), the received bytes (unless the
// next control tick is near: they wait for its pass), and the robot's
// telemetry() (a frame when one is due); then sleep until the next interrupt
// (at most 1 ms: the clock's) unless one came during the pass. The TICK
// marker spans the pass to the motors' write (hal/markers.h): the control
// tick, which commands and telemetry's framing stay out of. No delay(),
// String, float or printf.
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
// A command's PWMs (STOP's 0) go on the motors at once, as the Python
// brain's plant sees them at the end of its millisecond, not at the next pass.
static void receive(uint32_t now_ms) {
    bool received_any = false;
    for (uint8_t run = 0; run < 2; ++run) {
        const uint8_t *received;
        const uint8_t n = uart_peek(received);
        if (!n) break;
        robot.receive(received, n, now_ms, uart_sink);
        uart_consume(n);
        received_any = true;
    }
    if (received_any) motors_write(robot.left_pwm(), robot.right_pwm());
}

// The millisecond of the last control(): the robot's brain (when its period
// is due) and its link watchdog run once in every millisecond.
static uint32_t controlled_ms;

// The pass's part up to the motors' write, and what the brain defers to
// just after it: the control tick, when one is due.
static void control(uint32_t now_ms) {
    controlled_ms = now_ms;
    int32_t left_ticks;
    int32_t right_ticks;
    encoders_read(left_ticks, right_ticks);
    robot.control(now_ms, left_ticks, right_ticks);
    motors_write(robot.left_pwm(), robot.right_pwm());
    marker_tick_end(robot.ticked());
    robot.after_control();
}

// A reply waiting for room in a full TX ring (87 us a byte: a GAINS reply
// behind telemetry waits up to ~4.7 ms) runs the millisecond's control() in
// the wait, so that no control tick waits behind it. The reply is whole by
// then (frame.h builds a frame before writing it), and the command it answers
// has taken effect, as in the Python brain, whose replies never wait.
void alex_hal::uart_while_waiting() {
    const uint32_t now_ms = clock_ms();
    if (now_ms == controlled_ms) return;
    marker_tick_begin();
    control(now_ms);
}

void loop() {
    marker_tick_begin();
    watchdog_feed();
    const uint32_t now_ms = clock_ms();
    control(now_ms);
    // Commands after the motors' write, and not while the next control tick
    // is near (robot.h commands_open): none makes a control tick late.
    const bool commands = robot.commands_open(now_ms);
    if (commands) receive(now_ms);
    robot.telemetry(now_ms, uart_tx_room(), uart_sink);
    // Sleep only if no millisecond and no byte to handle came during the pass.
    idle_until_interrupt([now_ms, commands]() {
        return clock_ms_interrupts_off() != now_ms || (commands && uart_rx_pending());
    });
}

int main() {
    setup();
    for (;;) loop();
}
