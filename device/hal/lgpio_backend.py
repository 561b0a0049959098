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


CLAIM_HINT = ("if alex.service is running it holds these pins: stop it first "
              "(sudo systemctl stop alex), or close whatever else uses them")


class LgpioPin:
    def __init__(self, hal, pin_id, mode, value=None):
        self.id = pin_id
        self.mode = mode
        self._hal = hal
        lg = hal.lgpio
        if mode == OUT:
            hal.call("claim GPIO%d as output" % pin_id, CLAIM_HINT, lg.gpio_claim_output,
                     hal.handle, pin_id, 1 if value else 0)
        else:
            hal.call("claim GPIO%d as input" % pin_id, CLAIM_HINT, lg.gpio_claim_input,
                     hal.handle, pin_id)
        hal.claimed.append(pin_id)

    def value(self, level=None):
        hal = self._hal
        if level is None:
            return hal.call("read GPIO%d" % self.id, None, hal.lgpio.gpio_read, hal.handle, self.id)
        hal.call("write GPIO%d" % self.id, None, hal.lgpio.gpio_write, hal.handle, self.id,
                 1 if level else 0)
        return None


def chip_from_environment(text):
    """$ALEX_GPIOCHIP: a gpiochip number (0, 4, ...)."""
    from device.hal import HalUnavailable
    text = text.strip()
    if not text.isdigit():
        raise HalUnavailable("ALEX_GPIOCHIP must be a gpiochip number such as 0 or 4 (see "
                             "`ls /dev/gpiochip*`), not %r" % text)
    return int(text)


class LgpioHal(HostClock):
    name = "lgpio"
    IN = IN
    OUT = OUT

    def __init__(self, chip=None):
        import os
        HostClock.__init__(self)
        self.lgpio = require_module("lgpio")
        chosen = os.getenv("ALEX_GPIOCHIP") or ""
        if chip is None and chosen.strip():
            chip = chip_from_environment(chosen)
        self.handle = self._open_chip(chip)
        self.claimed = []
        self._alerts = set()
        self.Pin = PinFactory(lambda pin_id, mode, value: LgpioPin(self, pin_id, mode, value))

    def call(self, what, hint, function, *args):
        """function(*args), with lgpio's failures as HalUnavailable saying what
        failed. lgpio raises lgpio.error by default (lgpio.exceptions = True),
        and returns a negative code when that is turned off: both are handled."""
        lg = self.lgpio
        try:
            status = function(*args)
        except lg.error as error:
            self._fail(what, str(error), hint)
        if isinstance(status, int) and not isinstance(status, bool) and status < 0:
            try:
                text = lg.error_text(status)
            except Exception:        # an unknown code: its number is all we have
                text = "error %d" % status
            self._fail(what, text, hint)
        return status

    def _fail(self, what, text, hint):
        from device.hal import HalUnavailable
        raise HalUnavailable("lgpio could not %s: %s%s" % (what, text, "; " + hint if hint else ""))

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
            if isinstance(handle, int) and handle < 0:     # lgpio.exceptions turned off
                last_error = "error %d" % handle
                continue
            if chip is not None:
                return handle
            try:
                label = lg.gpio_get_chip_info(handle)[3]
            except (lg.error, IndexError, TypeError):     # TypeError: a negative code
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
            self.call("watch GPIO%d for edges" % pin_id, CLAIM_HINT, lg.gpio_claim_alert,
                      self.handle, pin_id, lg.RISING_EDGE)
            self._alerts.add(pin_id)
        stamps_ns = []
        done = threading.Event()

        def on_edge(chip, gpio, level, timestamp_ns):
            # level 2 is lgpio's watchdog report, not an edge
            if level == 1 and len(stamps_ns) < count:
                stamps_ns.append(timestamp_ns)
                if len(stamps_ns) >= count:
                    done.set()

        callback = self.call("listen to GPIO%d" % pin_id, None, lg.callback, self.handle, pin_id,
                             lg.RISING_EDGE, on_edge)
        try:
            done.wait(timeout_us / 1e6)
        finally:
            callback.cancel()
        return [us_to_ticks(ns // 1000) for ns in stamps_ns[:count]]

    def close(self):
        lg = self.lgpio
        for pin_id in self.claimed:
            try:
                lg.gpio_free(self.handle, pin_id)
            except lg.error:
                pass
        self.claimed = []
        try:
            lg.gpiochip_close(self.handle)
        except lg.error:
            pass
