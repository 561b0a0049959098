"""Tick arithmetic shared by the back-ends: microseconds wrapping at 2**30, as
MicroPython's time.ticks_us, so driver code never sees a difference."""

TICKS_PERIOD = 1 << 30
TICKS_MAX = TICKS_PERIOD - 1
TICKS_HALF = TICKS_PERIOD >> 1

IN = 0
OUT = 1


def ticks_diff(end, start):
    """end - start in µs, right across a wrap (valid for |diff| < 2**29)."""
    return ((end - start + TICKS_HALF) & TICKS_MAX) - TICKS_HALF


def ticks_add(ticks, delta_us):
    return (ticks + delta_us) & TICKS_MAX


def us_to_ticks(time_us):
    return int(time_us) & TICKS_MAX


class PinFactory:
    """hal.Pin: called like machine.Pin(id, mode), with Pin.IN and Pin.OUT on it."""
    IN = IN
    OUT = OUT

    def __init__(self, make_pin):
        self._make_pin = make_pin

    def __call__(self, pin_id, mode=IN, value=None):
        return self._make_pin(pin_id, mode, value)


class HostClock:
    """ticks_us/ticks_diff/ticks_add/sleep_us from the host's monotonic clock,
    for the CPython back-ends (lgpio, RPi.GPIO); MicroPython has its own."""

    def __init__(self):
        import time
        self._time = time

    def ticks_us(self):
        return us_to_ticks(self._time.monotonic_ns() // 1000)

    def ticks_diff(self, end, start):
        return ticks_diff(end, start)

    def ticks_add(self, ticks, delta_us):
        return ticks_add(ticks, delta_us)

    def sleep_us(self, delta_us):
        self._time.sleep(delta_us / 1e6)
