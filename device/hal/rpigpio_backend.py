"""The RPi.GPIO back-end, for older Pis (it does not run on a Pi 5). RPi.GPIO
gives no kernel timestamps, so edges are stamped with time.monotonic_ns() in
its callback thread: expect tens of µs of jitter, which the driver's median
and averaging over many periods absorb."""
from device.hal import require_module
from device.hal.ticks import IN, OUT, HostClock, PinFactory, us_to_ticks


class RpiGpioPin:
    def __init__(self, hal, pin_id, mode, value=None):
        self.id = pin_id
        self.mode = mode
        self._gpio = hal.gpio
        if mode == OUT:
            self._gpio.setup(pin_id, self._gpio.OUT, initial=1 if value else 0)
        else:
            self._gpio.setup(pin_id, self._gpio.IN)

    def value(self, level=None):
        if level is None:
            return self._gpio.input(self.id)
        self._gpio.output(self.id, 1 if level else 0)
        return None


class RpiGpioHal(HostClock):
    name = "rpigpio"
    IN = IN
    OUT = OUT

    def __init__(self):
        HostClock.__init__(self)
        require_module("rpigpio", "RPi.GPIO")
        import RPi.GPIO as GPIO
        self.gpio = GPIO
        self.gpio.setwarnings(False)
        self.gpio.setmode(self.gpio.BCM)
        self.Pin = PinFactory(lambda pin_id, mode, value: RpiGpioPin(self, pin_id, mode, value))

    def edge_times_us(self, pin, count, timeout_us):
        import threading
        pin_id = pin.id if hasattr(pin, "id") else pin
        stamps_ns = []
        done = threading.Event()
        clock = self._time.monotonic_ns

        def on_edge(channel):
            if len(stamps_ns) < count:
                stamps_ns.append(clock())
                if len(stamps_ns) >= count:
                    done.set()

        self.gpio.add_event_detect(pin_id, self.gpio.RISING, callback=on_edge)
        try:
            done.wait(timeout_us / 1e6)
        finally:
            self.gpio.remove_event_detect(pin_id)
        return [us_to_ticks(ns // 1000) for ns in stamps_ns[:count]]

    def close(self):
        self.gpio.cleanup()
