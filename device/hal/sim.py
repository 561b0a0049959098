"""The sim back-end: pins whose input waveforms come from a model, and a clock
that the caller (a test, the twin) controls. Nothing here reads a real clock,
so a run is deterministic and faster than real time.

Time only moves when the code under test waits: sleep_us() and
edge_times_us() advance it, and so do the per-call costs below, which let a
benchmark include what a real Pi spends outside the waveform.

    edge_jitter_us     1-sigma noise on each edge timestamp (IRQ latency)
    pin_write_us       cost of one Pin.value(x) on an output
    call_overhead_us   cost of setting up one edge_times_us() call
    edge_drop_probability  chance that an edge is lost (an event queue overrun)
"""
from shared.color.rng import Rng

from device.hal.ticks import IN, OUT, PinFactory, ticks_add, ticks_diff, us_to_ticks


class SimPin:
    def __init__(self, hal, pin_id, mode, value=None):
        self.id = pin_id
        self.mode = mode
        self._hal = hal
        if value is not None:
            self.value(value)

    def value(self, level=None):
        if level is None:
            return self._hal.level_of(self.id)
        self._hal.write(self.id, 1 if level else 0)
        return None

    def __repr__(self):
        return "SimPin(%r, %s)" % (self.id, "OUT" if self.mode == OUT else "IN")


class SimHal:
    name = "sim"
    IN = IN
    OUT = OUT

    def __init__(self, start_us=0, edge_jitter_us=0.0, pin_write_us=0.0,
                 call_overhead_us=0.0, seed=1, edge_drop_probability=0.0):
        self.now_us = float(start_us)
        self.edge_jitter_us = edge_jitter_us
        self.pin_write_us = pin_write_us
        self.call_overhead_us = call_overhead_us
        self.edge_drop_probability = edge_drop_probability
        self.rng = Rng(seed)
        self.Pin = PinFactory(self._make_pin)
        self._levels = {}
        self._sources = {}
        self._listeners = []
        self.edge_calls = 0

    # the clock
    def ticks_us(self):
        return us_to_ticks(self.now_us)

    def ticks_diff(self, end, start):
        return ticks_diff(end, start)

    def ticks_add(self, ticks, delta_us):
        return ticks_add(ticks, delta_us)

    def advance_us(self, delta_us):
        if delta_us > 0:
            self.now_us += delta_us

    def sleep_us(self, delta_us):
        self.advance_us(delta_us)

    # pins and the models behind them
    def _make_pin(self, pin_id, mode, value):
        return SimPin(self, pin_id, mode, value)

    def attach(self, pin_id, source):
        """source drives pin_id: next_edge_us(now_us) -> time of the next rising
        edge or None (none will come), level(now_us) -> 0/1."""
        self._sources[pin_id] = source

    def add_listener(self, callback):
        """callback(pin_id, level, now_us) on every output write."""
        self._listeners.append(callback)

    def write(self, pin_id, level):
        self.advance_us(self.pin_write_us)
        self._levels[pin_id] = level
        for callback in self._listeners:
            callback(pin_id, level, self.now_us)

    def level_of(self, pin_id):
        source = self._sources.get(pin_id)
        if source is not None:
            return source.level(self.now_us)
        return self._levels.get(pin_id, 0)

    def edge_times_us(self, pin, count, timeout_us):
        self.edge_calls += 1
        self.advance_us(self.call_overhead_us)
        pin_id = pin.id if hasattr(pin, "id") else pin
        source = self._sources.get(pin_id)
        deadline_us = self.now_us + timeout_us
        stamps = []
        last_us = None
        while len(stamps) < count:
            edge_us = source.next_edge_us(self.now_us) if source is not None else None
            if edge_us is None or edge_us > deadline_us:
                self.now_us = deadline_us
                break
            self.now_us = edge_us
            if self.edge_drop_probability and self.rng.uniform() < self.edge_drop_probability:
                continue
            stamp_us = edge_us
            if self.edge_jitter_us:
                stamp_us += self.rng.gauss(0.0, self.edge_jitter_us)
            if last_us is not None and stamp_us <= last_us:
                stamp_us = last_us + 0.001    # the kernel never reorders events
            last_us = stamp_us
            stamps.append(us_to_ticks(stamp_us + 0.5))
        return stamps

    def close(self):
        self._listeners = []
