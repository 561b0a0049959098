// The Uno's pin map and the timers the firmware takes: the one place to change
// the wiring (docs/firmware.md has the wiring table). AVR only.
//
// Timers:
//   Timer0  fast PWM, clk/64 (976.6 Hz): the left motor, OC0B = D5 and OC0A = D6.
//           The Arduino core's millis() does not run (the sketch's main() never
//           calls the core's init()): the firmware keeps one time base, Timer2,
//           so millis(), micros() and delay() must not be used.
//   Timer1  8-bit fast PWM, clk/64 (976.6 Hz, the same as Timer0 so both wheels
//           see the same driver behaviour): the right motor, OC1A = D9, OC1B = D10.
//   Timer2  CTC, clk/64, OCR2A = 249: an interrupt every 1.000 ms exactly, the
//           millisecond clock the robot's control period is counted on.
#ifndef ALEX_HAL_PINS_H
#define ALEX_HAL_PINS_H
#include <avr/io.h>

namespace alex_hal {

// -- Motors: one DRV8833 per wheel (inputs IN1/IN2 of one H-bridge) -----------
// Slow decay (drive and brake), as the twin's plant models it: forward is
// IN1 high and the PWM on IN2 (inverted: the bridge drives while IN2 is low);
// reverse is IN2 high and the PWM on IN1; 0 is both high (brake). One timer
// output per input does it with no extra pin: the idle input's compare
// output is disconnected, so it is a plain high pin (hal/motors.cpp).
static const uint8_t LEFT_IN1_BIT = PD5;    // D5, OC0B
static const uint8_t LEFT_IN2_BIT = PD6;    // D6, OC0A
static const uint8_t RIGHT_IN1_BIT = PB1;   // D9, OC1A
static const uint8_t RIGHT_IN2_BIT = PB2;   // D10, OC1B
// Both drivers' nSLEEP: low (drivers off, outputs high-Z) from reset until
// the PWM is set up at 0. A breakout whose nSLEEP has its own pull-up works
// with this pin unconnected.
static const uint8_t MOTOR_SLEEP_BIT = PB0; // D8

// A wheel that turns backwards for a positive PWM (mirror-mounted motor, leads
// swapped): flip it here instead of rewiring.
static const bool LEFT_MOTOR_REVERSED = false;
static const bool RIGHT_MOTOR_REVERSED = false;

// -- Encoders: channel A on an external interrupt, channel B read in its ISR ---
// Every edge of A counts (2x decoding): +1 when A differs from B after the
// edge (A leads B), -1 when they are equal. So a wheel's count per revolution
// (ticks_per_rev) is twice the encoder's lines per wheel revolution.
static const uint8_t LEFT_A_BIT = PD2;      // D2, INT0
static const uint8_t LEFT_B_BIT = PD4;      // D4
static const uint8_t RIGHT_A_BIT = PD3;     // D3, INT1
static const uint8_t RIGHT_B_BIT = PD7;     // D7
// A wheel whose count falls when it rolls forward: flip it here.
static const bool LEFT_ENCODER_REVERSED = false;
static const bool RIGHT_ENCODER_REVERSED = false;

// -- Markers for the simavr harness (and a logic analyser) --------------------
// TICK (A0): high for the duration of every robot.tick() call.
// CONTROL (A1): written right after each tick() returns, before TICK falls:
// high when that tick ran the brain (robot.ticked()). So a TICK pulse that
// ends with CONTROL high is one control tick: both wheels plus the brain.
static const uint8_t MARKER_TICK_BIT = PC0;    // A0
static const uint8_t MARKER_CONTROL_BIT = PC1; // A1

// -- UART: D0 (RXD) and D1 (TXD), 115200 8N1 (hal/uart.h) ----------------------

}  // namespace alex_hal
#endif
