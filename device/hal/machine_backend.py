"""The MicroPython back-end: machine.Pin and time.ticks_us, native on a board.
Edges are stamped in a hard IRQ (hard=True: the handler runs at the edge, not
when the scheduler gets to it) into a preallocated array, so the handler
allocates nothing; the caller polls with a deadline. Ports whose Pin.irq()
takes no `hard` argument get a soft IRQ, with the scheduler's latency as
extra jitter."""
from device.hal import HalUnavailable, require_module
from device.hal.ticks import IN, OUT, PinFactory

POLL_US = 50


class MachineHal:
    name = "machine"
    IN = IN
    OUT = OUT

    def __init__(self, max_edges=256):
        machine = require_module("machine")
        if not hasattr(machine, "Pin"):
            raise HalUnavailable("this MicroPython port has no machine.Pin (the unix port has none): "
                                 "use ALEX_HAL=sim there")
        import time
        from array import array
        self._machine = machine
        self._time = time
        self._stamps = array("i", [0] * max_edges)
        self._count = array("i", [0, 0])      # edges seen, edges wanted
        self.Pin = PinFactory(self._make_pin)

    def _make_pin(self, pin_id, mode, value):
        Pin = self._machine.Pin
        if mode == OUT:
            return Pin(pin_id, Pin.OUT, value=1 if value else 0)
        return Pin(pin_id, Pin.IN)

    def ticks_us(self):
        return self._time.ticks_us()

    def ticks_diff(self, end, start):
        return self._time.ticks_diff(end, start)

    def ticks_add(self, ticks, delta_us):
        return self._time.ticks_add(ticks, delta_us)

    def sleep_us(self, delta_us):
        self._time.sleep_us(int(delta_us))

    def edge_times_us(self, pin, count, timeout_us):
        count = min(count, len(self._stamps))
        stamps, seen = self._stamps, self._count
        ticks_us = self._time.ticks_us
        seen[0], seen[1] = 0, count

        def on_edge(_pin):
            n = seen[0]
            if n < seen[1]:
                stamps[n] = ticks_us() & 0x3FFFFFFF
                seen[0] = n + 1

        Pin = self._machine.Pin
        try:
            pin.irq(trigger=Pin.IRQ_RISING, handler=on_edge, hard=True)
        except TypeError:        # this port's irq() has no `hard`: a soft IRQ
            pin.irq(trigger=Pin.IRQ_RISING, handler=on_edge)
        start = ticks_us()
        try:
            while seen[0] < count and self._time.ticks_diff(ticks_us(), start) < timeout_us:
                self._time.sleep_us(POLL_US)
        finally:
            pin.irq(handler=None)
        return [stamps[i] for i in range(seen[0])]

    def close(self):
        pass
