"""Fixed-point arithmetic that the C++ firmware copies operation for operation.

Formats (the suffix of a name says which one a value is in):
    _q15   fractions, 1.0 == ONE_Q15 == 32768. Memberships and rule strengths
           live in [0, ONE_Q15]. Held in int32 on the AVR (32768 needs 17 bits).
    _q16   gains and scale factors, 1.0 == ONE_Q16 == 65536.
    _u     a position on a fuzzy variable's universe, normalised so that the
           range [lo, hi] maps to [0, SPAN_U] (SPAN_U == 4096).

Rules that keep CPython, MicroPython and C++ bit-identical:
    * every intermediate stays within +-2**30, so MicroPython keeps it a small
      int (no heap) and C++ can use int32_t without overflow;
    * rounding is explicit and symmetric (half away from zero), never Python's
      floor division or banker's round() on a negative value, and never C's
      truncating '/' or implementation-defined '>>' on a negative value;
    * saturation is explicit.
"""

ONE_Q15 = 1 << 15
ONE_Q16 = 1 << 16
SPAN_U = 1 << 12
INT_LIMIT = 1 << 30


def saturate(value, low, high):
    if value < low:
        return low
    if value > high:
        return high
    return value


def div_round(numerator, denominator):
    """numerator / denominator rounded half away from zero (denominator != 0)."""
    negative = (numerator < 0) != (denominator < 0)
    if numerator < 0:
        numerator = -numerator
    if denominator < 0:
        denominator = -denominator
    quotient = (numerator + (denominator >> 1)) // denominator
    return -quotient if negative else quotient


def shr_round(value, shift):
    """value / 2**shift rounded half away from zero (shift >= 1)."""
    half = 1 << (shift - 1)
    if value < 0:
        return -((half - value) >> shift)
    return (value + half) >> shift


def mul_q15(a, b_q15):
    """a * b, with b a Q15 fraction; |a| <= 2**15 keeps the product in range."""
    return shr_round(a * b_q15, 15)


def to_fixed(value, fraction_bits):
    """A float to fixed point, half away from zero. Configuration time only."""
    scaled = value * (1 << fraction_bits)
    if scaled < 0:
        return -int(-scaled + 0.5)
    return int(scaled + 0.5)


def from_fixed(value, fraction_bits):
    return value / (1 << fraction_bits)


def mantissa_shift(factor, mantissa_bits, max_shift):
    """factor ~= mantissa / 2**shift, with the largest shift <= max_shift that
    keeps |mantissa| < 2**mantissa_bits. Configuration time only: a constant
    factor becomes an integer multiply and a rounding shift (mul_shift)."""
    if factor == 0:
        return 0, 0
    limit = 1 << mantissa_bits
    shift = 0
    while shift < max_shift and abs(to_fixed(factor, shift + 1)) < limit:
        shift += 1
    mantissa = to_fixed(factor, shift)
    if abs(mantissa) >= limit:
        raise ValueError("factor %r does not fit a %d-bit mantissa" % (factor, mantissa_bits))
    return mantissa, shift


def mul_shift(value, mantissa, shift):
    """value * mantissa / 2**shift, rounded half away from zero."""
    product = value * mantissa
    if shift == 0:
        return product
    return shr_round(product, shift)
