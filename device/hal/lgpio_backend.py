"""The lgpio back-end: the default on a Raspberry Pi and the only one that works
on a Pi 5 (RP1). Edges are timed from the kernel's GPIO event timestamps (ns),
which lgpio passes to the callback: Python's own scheduling delays when a
callback runs, but not the time stamped on the edge.

Debian's python3-lgpio provides the module; the venv must see it
(--system-site-packages).
"""
from device.hal import require_module
from device.hal.ticks import IN, OUT, HostClock, PinFactory, us_to_ticks

# The 40-pin header's gpiochip: 0 on Pi 1-4 and on a Pi 5 with kernel >= 6.6.45,
# 4 on a Pi 5 with an older kernel (where chip 0 is the SoC's gpio-brcmstb).
# Labels tell them apart.
HEADER_CHIP_LABELS = ("pinctrl-rp1", "pinctrl-bcm2711", "pinctrl-bcm2835")


class LgpioPin:
    def __init__(self, hal, pin_id, mode, value=None):
        self.id = pin_id
        self.mode = mode
        self._hal = hal
        lg = hal.lgpio
        if mode == OUT:
            hal.check(lg.gpio_claim_output(hal.handle, pin_id, 1 if value else 0), "claim GPIO%d as output" % pin_id)
        else:
            hal.check(lg.gpio_claim_input(hal.handle, pin_id), "claim GPIO%d as input" % pin_id)
        hal.claimed.append(pin_id)

    def value(self, level=None):
        lg = self._hal.lgpio
        if level is None:
            return lg.gpio_read(self._hal.handle, self.id)
        lg.gpio_write(self._hal.handle, self.id, 1 if level else 0)
        return None


class LgpioHal(HostClock):
    name = "lgpio"
    IN = IN
    OUT = OUT

    def __init__(self, chip=None):
        import os
        HostClock.__init__(self)
        self.lgpio = require_module("lgpio")
        if chip is None and os.getenv("ALEX_GPIOCHIP"):
            chip = int(os.getenv("ALEX_GPIOCHIP"))
        self.handle = self._open_chip(chip)
        self.claimed = []
        self._alerts = set()
        self.Pin = PinFactory(lambda pin_id, mode, value: LgpioPin(self, pin_id, mode, value))

    def check(self, status, what):
        if isinstance(status, int) and status < 0:
            from device.hal import HalUnavailable
            raise HalUnavailable("lgpio could not %s: %s" % (what, self.lgpio.error_text(status)))
        return status

    def _open_chip(self, chip):
        lg = self.lgpio
        candidates = [chip] if chip is not None else [0, 4]
        last_error = None
        for number in candidates:
            try:
                handle = lg.gpiochip_open(number)
            except lg.error as error:
                last_error = error
                continue
            if chip is not None:
                return handle
            try:
                label = lg.gpio_get_chip_info(handle)[3]
            except (lg.error, IndexError):
                label = ""
            if label in HEADER_CHIP_LABELS or number == candidates[-1]:
                return handle
            lg.gpiochip_close(handle)
        from device.hal import HalUnavailable
        raise HalUnavailable("lgpio could not open a gpiochip (%s): is this a Raspberry Pi, and is "
                             "the user in the 'gpio' group? Set ALEX_GPIOCHIP to choose one." % last_error)

    def edge_times_us(self, pin, count, timeout_us):
        import threading
        lg = self.lgpio
        pin_id = pin.id if hasattr(pin, "id") else pin
        if pin_id not in self._alerts:
            self.check(lg.gpio_claim_alert(self.handle, pin_id, lg.RISING_EDGE), "watch GPIO%d for edges" % pin_id)
            self._alerts.add(pin_id)
        stamps_ns = []
        done = threading.Event()

        def on_edge(chip, gpio, level, timestamp_ns):
            # level 2 is lgpio's watchdog report, not an edge
            if level == 1 and len(stamps_ns) < count:
                stamps_ns.append(timestamp_ns)
                if len(stamps_ns) >= count:
                    done.set()

        callback = lg.callback(self.handle, pin_id, lg.RISING_EDGE, on_edge)
        try:
            done.wait(timeout_us / 1e6)
        finally:
            callback.cancel()
        return [us_to_ticks(ns // 1000) for ns in stamps_ns[:count]]

    def close(self):
        for pin_id in self.claimed:
            try:
                self.lgpio.gpio_free(self.handle, pin_id)
            except self.lgpio.error:
                pass
        self.lgpio.gpiochip_close(self.handle)
