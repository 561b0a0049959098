"""The machine-style HAL: back-end choice, clear errors for missing packages,
the sim back-end's clock and edge timing, and the lgpio back-end driven by a
fake lgpio module (GPIO is the one thing we may fake)."""
import sys
import threading
import types

import pytest

from device.hal import BACKENDS, HalUnavailable, backend_name, open_hal
from device.hal.sim import SimHal
from device.hal.ticks import TICKS_PERIOD, ticks_add, ticks_diff


def test_backend_from_argument_then_environment_then_default(monkeypatch, tmp_path):
    monkeypatch.setenv("ALEX_CONFIG", str(tmp_path / "no_config.toml"))
    monkeypatch.setenv("ALEX_HAL", "sim")
    assert backend_name() == "sim"
    assert backend_name("rpigpio") == "rpigpio"       # --hal beats the environment
    monkeypatch.setenv("ALEX_HAL", "RPi.GPIO")
    assert backend_name() == "rpigpio"
    monkeypatch.delenv("ALEX_HAL")
    assert backend_name() == "lgpio"                   # CPython's default: the Pi's


def test_unknown_backend_lists_the_choices():
    with pytest.raises(HalUnavailable) as info:
        backend_name("pigpio")
    for name in BACKENDS:
        assert name in str(info.value)


@pytest.mark.parametrize("backend, package", [("lgpio", "lgpio"), ("rpigpio", "RPi.GPIO"),
                                              ("machine", "machine")])
def test_missing_package_is_named(backend, package, monkeypatch):
    monkeypatch.setitem(sys.modules, package, None)     # import fails, as on a desktop
    if "." in package:
        monkeypatch.setitem(sys.modules, package.split(".")[0], None)
    with pytest.raises(HalUnavailable) as info:
        open_hal(backend)
    message = str(info.value)
    assert "'%s'" % package in message and "ALEX_HAL=sim" in message


def test_ticks_wrap_like_micropython():
    near_wrap = TICKS_PERIOD - 10
    later = ticks_add(near_wrap, 25)
    assert later == 15
    assert ticks_diff(later, near_wrap) == 25
    assert ticks_diff(near_wrap, later) == -25


def test_sim_pins_and_clock():
    hal = SimHal(start_us=1000)
    pin = hal.Pin(5, hal.Pin.OUT, 1)
    assert pin.value() == 1
    pin.value(0)
    assert pin.value() == 0
    t0 = hal.ticks_us()
    hal.sleep_us(250)
    assert hal.ticks_diff(hal.ticks_us(), t0) == 250


class SteadyWave:
    def __init__(self, period_us, first_us=10.0):
        self.period_us = period_us
        self.next_us = first_us

    def next_edge_us(self, now_us):
        while self.next_us < now_us:
            self.next_us += self.period_us
        edge, self.next_us = self.next_us, self.next_us + self.period_us
        return edge

    def level(self, now_us):
        return 0


def test_sim_edge_times_are_the_waveform_edges():
    hal = SimHal()
    hal.attach(7, SteadyWave(100.0))
    stamps = hal.edge_times_us(hal.Pin(7), 5, timeout_us=10000)
    assert [ticks_diff(b, a) for a, b in zip(stamps, stamps[1:])] == [100] * 4
    assert hal.now_us == pytest.approx(410.0)          # the clock stops at the last edge


def test_sim_edge_timeout_returns_what_came_and_stops_at_the_deadline():
    hal = SimHal(start_us=500)
    hal.attach(7, SteadyWave(3000.0, first_us=600.0))
    stamps = hal.edge_times_us(7, 10, timeout_us=5000)
    assert len(stamps) == 2                            # 600 and 3600, then the deadline
    assert hal.now_us == pytest.approx(5500.0)
    assert hal.edge_times_us(99, 3, timeout_us=1000) == []   # nothing attached: no edges
    assert hal.now_us == pytest.approx(6500.0)


class FakeLgpio(types.ModuleType):
    """Just enough of lgpio: claims, reads/writes, and callbacks that deliver
    kernel-style ns timestamps from another thread, as lgpio's do."""
    RISING_EDGE = 1

    class error(Exception):
        pass

    def __init__(self, period_ns=250_000, edges=True):
        super().__init__("lgpio")
        self.period_ns, self.edges = period_ns, edges
        self.levels, self.claimed, self.freed, self.cancelled = {}, [], [], 0

    def gpiochip_open(self, chip):
        return 3

    def gpio_get_chip_info(self, handle):
        return (0, 54, "gpiochip0", "pinctrl-bcm2711")

    def gpiochip_close(self, handle):
        pass

    def gpio_claim_output(self, handle, gpio, level=0, flags=0):
        self.claimed.append(("out", gpio))
        self.levels[gpio] = level
        return 0

    def gpio_claim_input(self, handle, gpio, flags=0):
        self.claimed.append(("in", gpio))
        return 0

    def gpio_claim_alert(self, handle, gpio, edge, flags=0, notify=None):
        self.claimed.append(("alert", gpio))
        return 0

    def gpio_write(self, handle, gpio, level):
        self.levels[gpio] = level

    def gpio_read(self, handle, gpio):
        return self.levels.get(gpio, 0)

    def gpio_free(self, handle, gpio):
        self.freed.append(gpio)

    def callback(self, handle, gpio, edge, func):
        fake = self
        stop = threading.Event()

        def deliver():
            t_ns = 7_000_000_123
            while fake.edges and not stop.is_set():
                func(0, gpio, 1, t_ns)
                func(0, gpio, 2, t_ns + 5)      # a watchdog report: not an edge
                t_ns += fake.period_ns
                stop.wait(0.0001)

        thread = threading.Thread(target=deliver, daemon=True)
        thread.start()

        class Callback:
            def cancel(self_inner):
                stop.set()
                thread.join(1)
                fake.cancelled += 1
        return Callback()


def test_lgpio_backend_times_edges_from_kernel_timestamps(monkeypatch):
    fake = FakeLgpio(period_ns=250_000)
    monkeypatch.setitem(sys.modules, "lgpio", fake)
    hal = open_hal("lgpio")
    out = hal.Pin(24, hal.Pin.IN)
    s2 = hal.Pin(22, hal.Pin.OUT)
    s2.value(1)
    assert fake.levels[22] == 1
    stamps = hal.edge_times_us(out, 6, timeout_us=2_000_000)
    assert [hal.ticks_diff(b, a) for a, b in zip(stamps, stamps[1:])] == [250] * 5
    assert fake.cancelled == 1
    hal.close()
    assert sorted(fake.freed) == [22, 24]


def test_lgpio_backend_times_out_without_edges(monkeypatch):
    import time
    monkeypatch.setitem(sys.modules, "lgpio", FakeLgpio(edges=False))
    hal = open_hal("lgpio")
    start = time.monotonic()
    assert hal.edge_times_us(hal.Pin(24, hal.Pin.IN), 3, timeout_us=50_000) == []
    assert 0.04 < time.monotonic() - start < 1.0


def test_lgpio_finds_the_header_chip_on_an_old_kernel_pi5(monkeypatch):
    class Pi5OldKernel(FakeLgpio):
        labels = {0: "gpio-brcmstb@107d508500", 4: "pinctrl-rp1"}

        def __init__(self):
            super().__init__()
            self.closed = []

        def gpiochip_open(self, chip):
            return 100 + chip

        def gpio_get_chip_info(self, handle):
            return (0, 54, "gpiochip%d" % (handle - 100), self.labels[handle - 100])

        def gpiochip_close(self, handle):
            self.closed.append(handle)

    fake = Pi5OldKernel()
    monkeypatch.setitem(sys.modules, "lgpio", fake)
    monkeypatch.delenv("ALEX_GPIOCHIP", raising=False)
    assert open_hal("lgpio").handle == 104 and fake.closed == [100]
    monkeypatch.setenv("ALEX_GPIOCHIP", "0")               # the user's choice wins
    assert open_hal("lgpio").handle == 100


class BusyLgpio(FakeLgpio):
    """GPIO24 is held by another process (alex.service): lgpio raises, as it
    does by default, or returns the negative code with lgpio.exceptions off."""
    LG_GPIO_BUSY = -50

    def __init__(self, raising=True):
        super().__init__()
        self.raising, self.closed = raising, 0

    def error_text(self, code):
        return "GPIO busy" if code == self.LG_GPIO_BUSY else "unknown"

    def gpio_claim_input(self, handle, gpio, flags=0):
        if self.raising:
            raise self.error("'GPIO busy'")
        return self.LG_GPIO_BUSY

    def gpiochip_close(self, handle):
        self.closed += 1


@pytest.mark.parametrize("raising", [True, False])
def test_lgpio_busy_pins_say_to_stop_the_service_and_free_the_others(monkeypatch, raising):
    from device.hal import HalUnavailable
    from device.sensor_setup import open_sensor
    fake = BusyLgpio(raising)
    monkeypatch.setitem(sys.modules, "lgpio", fake)
    with pytest.raises(HalUnavailable) as info:
        open_sensor("lgpio")
    message = str(info.value)
    assert "GPIO24" in message and "busy" in message and "systemctl stop alex" in message
    assert sorted(fake.freed) == [17, 22, 23, 27] and fake.closed == 1   # nothing kept


@pytest.mark.parametrize("raising", [True, False])
def test_lgpio_alert_failure_is_named(monkeypatch, raising):
    from device.hal import HalUnavailable

    class NoAlert(FakeLgpio):
        def error_text(self, code):
            return "bad alert"

        def gpio_claim_alert(self, handle, gpio, edge, flags=0, notify=None):
            if raising:
                raise self.error("'GPIO busy'")
            return -7
    monkeypatch.setitem(sys.modules, "lgpio", NoAlert())
    hal = open_hal("lgpio")
    with pytest.raises(HalUnavailable) as info:
        hal.edge_times_us(hal.Pin(24, hal.Pin.IN), 3, timeout_us=10_000)
    assert "watch GPIO24" in str(info.value)


@pytest.mark.parametrize("text", ["abc", "-1", "4x", " "])
def test_bad_gpiochip_variable_is_named(monkeypatch, text):
    from device.hal import HalUnavailable
    monkeypatch.setitem(sys.modules, "lgpio", FakeLgpio())
    monkeypatch.setenv("ALEX_GPIOCHIP", text)
    if not text.strip():
        assert open_hal("lgpio").handle == 3            # blank: as if unset
        return
    with pytest.raises(HalUnavailable) as info:
        open_hal("lgpio")
    assert "ALEX_GPIOCHIP" in str(info.value) and repr(text.strip()) in str(info.value)


def test_lgpio_chip_that_cannot_open_is_named(monkeypatch):
    from device.hal import HalUnavailable

    class NoChip(FakeLgpio):
        def gpiochip_open(self, chip):
            raise self.error("can not open gpiochip")
    monkeypatch.setitem(sys.modules, "lgpio", NoChip())
    monkeypatch.delenv("ALEX_GPIOCHIP", raising=False)
    with pytest.raises(HalUnavailable) as info:
        open_hal("lgpio")
    assert "gpiochip" in str(info.value) and "ALEX_GPIOCHIP" in str(info.value)


@pytest.mark.parametrize("error", [RuntimeError("Cannot determine SOC peripheral base address"),
                                   PermissionError(13, "No access to /dev/mem")])
def test_rpigpio_that_cannot_run_here_suggests_lgpio(monkeypatch, error):
    from device.hal import HalUnavailable
    import builtins
    real_import = builtins.__import__

    def failing_import(name, *args, **kwargs):
        if name.startswith("RPi"):
            raise error
        return real_import(name, *args, **kwargs)
    monkeypatch.delitem(sys.modules, "RPi", raising=False)
    monkeypatch.delitem(sys.modules, "RPi.GPIO", raising=False)
    monkeypatch.setattr(builtins, "__import__", failing_import)
    with pytest.raises(HalUnavailable) as info:
        open_hal("rpigpio")
    assert "ALEX_HAL=lgpio" in str(info.value) and str(error) in str(info.value)


class FakeMachine(types.ModuleType):
    """machine.Pin whose irq() records how it was asked, and delivers edges."""

    def __init__(self, hard_supported):
        super().__init__("machine")
        fake = self
        self.irq_calls = []

        class Pin:
            IN, OUT, IRQ_RISING = 0, 1, 1

            def __init__(self, pin_id, mode, value=None):
                self.id = pin_id

            def irq(self, trigger=None, handler=None, **kwargs):
                if "hard" in kwargs and not hard_supported:
                    raise TypeError("unexpected keyword argument 'hard'")
                fake.irq_calls.append(dict(kwargs, handler=handler is not None))
                if handler is not None:
                    for _ in range(3):
                        handler(self)
        self.Pin = Pin


class FakeTicks:
    def __init__(self):
        self.now = 1000

    def ticks_us(self):
        self.now += 10
        return self.now

    def ticks_diff(self, a, b):
        return a - b

    def sleep_us(self, us):
        self.now += us


@pytest.mark.parametrize("hard_supported", [True, False])
def test_machine_backend_uses_a_hard_irq_where_the_port_has_one(monkeypatch, hard_supported):
    fake = FakeMachine(hard_supported)
    monkeypatch.setitem(sys.modules, "machine", fake)
    hal = open_hal("machine")
    hal._time = FakeTicks()
    stamps = hal.edge_times_us(hal.Pin(24, hal.Pin.IN), 3, timeout_us=1000)
    assert len(stamps) == 3
    armed = fake.irq_calls[0]
    assert armed["handler"] and armed.get("hard") is (True if hard_supported else None)
    assert fake.irq_calls[-1]["handler"] is False            # disarmed afterwards


def test_backend_from_the_config_file_below_the_environment(monkeypatch, tmp_path):
    from shared.errors import ConfigError
    config = tmp_path / "alex.toml"
    config.write_text('# ALEX\n[hal]\nbackend = "rpigpio"\n')
    monkeypatch.setenv("ALEX_CONFIG", str(config))
    monkeypatch.delenv("ALEX_HAL", raising=False)
    assert backend_name() == "rpigpio"
    monkeypatch.setenv("ALEX_HAL", "sim")
    assert backend_name() == "sim"                     # the environment beats the file
    assert backend_name("lgpio") == "lgpio"            # and --hal beats both
    monkeypatch.delenv("ALEX_HAL")
    config.write_text('[hal]\nbackend = "gpiozero"\n')
    with pytest.raises(HalUnavailable) as info:
        backend_name()
    assert "'gpiozero'" in str(info.value) and str(config) in str(info.value)
    for text, clue in (("[hal\n", "corrupt"), ("[hal]\nbackend = 3\n", "must be a string")):
        config.write_text(text)
        with pytest.raises(ConfigError) as info:
            backend_name()
        assert str(config) in str(info.value) and clue in str(info.value)
    config.write_bytes(b"[hal]\nbackend = \"\xff\"\n")
    with pytest.raises(ConfigError):
        backend_name()
    config.write_text("[other]\nx = 1\n")             # no [hal] backend: the default
    assert backend_name() == "lgpio"
