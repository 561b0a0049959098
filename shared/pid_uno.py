"""The Uno's PID step: every gain at a fixed binary point, so a step has
constant shifts only (the firmware port makes them compile-time constants).

shared/pid.py's PIDFixed keeps 15-bit mantissas with a per-gain exponent that
follows each gain; on the ATmega328P that costs a variable shift (a loop) per
term and 2,300 cycles a step (../shared/ANCHORS.md). Here each gain's
exponent is fixed by its allowed range instead, and the operator's SET_GAINS
only changes mantissas:

    gain   fraction bits   range (per control tick)      resolution
    kp     8               0 .. 127.996                  1/256
    ki     16              0 .. 0.49998                  1/65536
    kd     8               0 .. 127.996                  1/256

The points are byte-aligned on purpose: the terms are Q16 PWM, so P and D
(Q8 products) move up by one byte, the I increment (a Q16 product) not at
all, and the output is the sum's high word, rounded. On the AVR a shift by 8
or 16 is a register move, where any other count is a loop of single-bit
shifts. A gain in Q16.16 (the wire's format) becomes its mantissa by one
rounding shift: kp_m = round(kp_q16 / 2**8), ki_m = ki_q16. The wire's
SET_GAINS ranges are these (shared/protocol/messages.py), so a gain the Uno
cannot hold is NACKed as out of range.

Per step (C types of the firmware port in brackets):
    error = sat(setpoint - measurement, +-ERROR_LIMIT)                    [int16]
    delta = sat(measurement - last measurement, +-ERROR_LIMIT)            [int16]
    p_q16 = sat(kp_m * error, +-2**20) << 8   (pre-limited: no overflow)  [int32]
    d_q16 = -(sat(kd_m * delta, +-2**20) << 8)   derivative on measurement:
                                     a setpoint step gives no kick        [int32]
    i_q16 += sat(ki_m * error, +-2**28), with PIDFixed's anti-windup     [int32]
    output = sat(round((p + i + d) / 2**16), out_min, out_max)            [int16]
Refinements, each PIDFixed's: derivative on measurement, conditional
integration and an integral clamp (integrate_within, the same function),
bumpless gain changes (set_gain_mantissas folds the P and D change into the
integral, so the output does not jump) and bumpless manual -> auto.

measure() and step() are the two halves of update(), so that a fuzzy tuner
(shared/fuzzy_pid_uno.py) can set the gains between them from this step's
error. Nothing here allocates after construction.
"""
from shared.errors import ConfigError
from shared.fixed import saturate, shr_round
from shared.pid import integrate_within, scaled_term

INPUT_LIMIT = (1 << 29) - 1     # setpoint and measurement, as PIDFixed's
ERROR_LIMIT = (1 << 14) - 1     # error and measurement delta: int16
MANTISSA_LIMIT = (1 << 15) - 1  # gain mantissas: int16
TERM_FRACTION_BITS = 16         # p, i, d in Q16 PWM
TERM_LIMIT_Q16 = (1 << 28) - 1  # each term: +-4096 PWM, far beyond any output
# |out_min|, |out_max|: so p + i + d stays within 2**30 (MicroPython's small
# ints on a 32-bit port: nothing allocates).
OUTPUT_LIMIT = (1 << 12) - 1

KP, KI, KD = 0, 1, 2
GAIN_FRACTION_BITS = (8, 16, 8)
# term = mantissa * signal >> TERM_SHIFTS[g] in Q16 (negative: a left shift)
TERM_SHIFTS = tuple(bits - TERM_FRACTION_BITS for bits in GAIN_FRACTION_BITS)
Q16_FRACTION_BITS = 16
# The largest Q16.16 gain that rounds to MANTISSA_LIMIT at its binary point.
GAIN_MAX_Q16 = tuple(MANTISSA_LIMIT << (Q16_FRACTION_BITS - bits) for bits in GAIN_FRACTION_BITS)


def mantissa_from_q16(value_q16, g):
    """Gain g (KP, KI or KD) given in Q16.16 as its mantissa (configuration)."""
    shift = Q16_FRACTION_BITS - GAIN_FRACTION_BITS[g]
    return shr_round(value_q16, shift) if shift else value_q16


def q16_from_mantissa(mantissa, g):
    """The gain a mantissa stands for, in Q16.16 (exact)."""
    return mantissa * (1 << (Q16_FRACTION_BITS - GAIN_FRACTION_BITS[g]))


def scaled_term_q16(mantissa, signal, shift):
    """mantissa * signal / 2**shift in Q16, rounded and saturated; a negative
    shift is a left shift (pre-limited, shared.pid.scaled_term)."""
    return scaled_term(mantissa, signal, shift, TERM_LIMIT_Q16)


class PIDUno:
    """Integer setpoint and measurement (ticks) in, integer PWM out; gains are
    mantissas at GAIN_FRACTION_BITS (set_gain_mantissas)."""

    def __init__(self, out_min, out_max):
        if not (isinstance(out_min, int) and isinstance(out_max, int)
                and -OUTPUT_LIMIT <= out_min < out_max <= OUTPUT_LIMIT):
            raise ConfigError(f"PIDUno output limits must be ints with "
                              f"-{OUTPUT_LIMIT} <= out_min < out_max <= {OUTPUT_LIMIT}, "
                              f"got {out_min!r} and {out_max!r}")
        self.out_min = out_min
        self.out_max = out_max
        self.out_min_q16 = out_min << TERM_FRACTION_BITS
        self.out_max_q16 = out_max << TERM_FRACTION_BITS
        self.integral_min_q16 = min(out_min, 0) << TERM_FRACTION_BITS
        self.integral_max_q16 = max(out_max, 0) << TERM_FRACTION_BITS
        self.gains = [0, 0, 0]      # kp, ki, kd mantissas in use
        self.reset()

    def reset(self, measurement=0):
        """Automatic mode, empty integral, no history."""
        self.auto = True
        self.error = 0
        self.delta = 0
        self.integral_q16 = 0
        self.p_q16 = 0
        self.d_q16 = 0
        self.last_measurement = saturate(measurement, -INPUT_LIMIT, INPUT_LIMIT)
        self.output = saturate(0, self.out_min, self.out_max)

    def set_gain_mantissas(self, kp_m, ki_m, kd_m, bumpless=True):
        """New gains from the next step on (each clamped to int16). With
        bumpless, the P and D change goes into the integral, so the last output
        stands (the seed retunes every step; SET_GAINS may come mid-motion)."""
        gains = self.gains
        gains[KP] = saturate(kp_m, -MANTISSA_LIMIT, MANTISSA_LIMIT)
        gains[KI] = saturate(ki_m, -MANTISSA_LIMIT, MANTISSA_LIMIT)
        gains[KD] = saturate(kd_m, -MANTISSA_LIMIT, MANTISSA_LIMIT)
        if bumpless and self.auto:
            new_p = scaled_term_q16(gains[KP], self.error, TERM_SHIFTS[KP])
            new_d = -scaled_term_q16(gains[KD], self.delta, TERM_SHIFTS[KD])
            integral = saturate(self.integral_q16 + (self.p_q16 - new_p),
                                self.integral_min_q16, self.integral_max_q16)
            self.integral_q16 = saturate(integral + (self.d_q16 - new_d),
                                         self.integral_min_q16, self.integral_max_q16)
            self.p_q16 = new_p
            self.d_q16 = new_d

    def set_manual(self, output):
        """Hold `output` (clamped); update() returns it and tracks the measurement."""
        self.auto = False
        self.output = saturate(output, self.out_min, self.out_max)

    def set_auto(self, setpoint, measurement):
        """Bumpless manual -> auto: the integral takes what P leaves of the held output."""
        setpoint = saturate(setpoint, -INPUT_LIMIT, INPUT_LIMIT)
        measurement = saturate(measurement, -INPUT_LIMIT, INPUT_LIMIT)
        self.error = saturate(setpoint - measurement, -ERROR_LIMIT, ERROR_LIMIT)
        self.last_measurement = measurement
        self.delta = 0
        self.d_q16 = 0
        self.p_q16 = scaled_term_q16(self.gains[KP], self.error, TERM_SHIFTS[KP])
        self.integral_q16 = saturate((self.output << TERM_FRACTION_BITS) - self.p_q16,
                                     self.integral_min_q16, self.integral_max_q16)
        self.auto = True

    def measure(self, setpoint, measurement):
        """The first half of a step: this step's error (returned) and the
        measurement's change; the terms are not touched."""
        setpoint = saturate(setpoint, -INPUT_LIMIT, INPUT_LIMIT)
        measurement = saturate(measurement, -INPUT_LIMIT, INPUT_LIMIT)
        error = saturate(setpoint - measurement, -ERROR_LIMIT, ERROR_LIMIT)
        self.delta = saturate(measurement - self.last_measurement, -ERROR_LIMIT, ERROR_LIMIT)
        self.last_measurement = measurement
        if self.auto:
            self.error = error
        return error

    def step(self):
        """The second half: the terms and the output with the gains in use."""
        if not self.auto:
            return self.output
        gains = self.gains
        error = self.error
        p_q16 = scaled_term_q16(gains[KP], error, TERM_SHIFTS[KP])
        d_q16 = -scaled_term_q16(gains[KD], self.delta, TERM_SHIFTS[KD])
        increment_q16 = scaled_term_q16(gains[KI], error, TERM_SHIFTS[KI])
        self.integral_q16 = integrate_within(self.integral_q16, increment_q16, p_q16 + d_q16,
                                             self.out_min_q16, self.out_max_q16,
                                             self.integral_min_q16, self.integral_max_q16)
        self.p_q16 = p_q16
        self.d_q16 = d_q16
        self.output = saturate(shr_round(p_q16 + self.integral_q16 + d_q16, TERM_FRACTION_BITS),
                               self.out_min, self.out_max)
        return self.output

    def update(self, setpoint, measurement):
        """One step; returns the PWM, within [out_min, out_max]."""
        self.measure(setpoint, measurement)
        return self.step()
