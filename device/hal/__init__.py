"""A small HAL shaped like MicroPython's `machine`, so the TCS3200 driver is the
same code on a Raspberry Pi (CPython), a MicroPython board and the desktop twin.

    from device.hal import open_hal
    hal = open_hal()                  # ALEX_HAL=lgpio|rpigpio|machine|sim, [hal] backend in
                                      # ~/.config/alex/alex.toml ($ALEX_CONFIG), or the default
    s2 = hal.Pin(22, hal.Pin.OUT)
    s2.value(1)
    t0 = hal.ticks_us(); ...; hal.ticks_diff(hal.ticks_us(), t0)
    edges = hal.edge_times_us(out_pin, 10, timeout_us=20000)

Every back-end offers the same methods:
    Pin(id, mode, value=None) -> pin with value([level])    (Pin.IN, Pin.OUT)
    ticks_us(), ticks_diff(a, b), ticks_add(a, us)          (wrap at 2**30, as MicroPython)
    sleep_us(us)
    edge_times_us(pin, count, timeout_us)
        the timestamps (ticks_us) of the next `count` rising edges on `pin`,
        fewer if `timeout_us` passes first: it never waits longer than that.
        lgpio takes them from the kernel's edge events, not Python's clock.
    close()

Back-ends: lgpio (default on a Pi; the only one that works on a Pi 5),
rpigpio (RPi.GPIO, older Pis), machine (a MicroPython board), sim (waveforms
from a model and a clock the caller controls).
"""
from shared.errors import AlexError

BACKENDS = ("lgpio", "rpigpio", "machine", "sim")
ENV_VAR = "ALEX_HAL"

# what each back-end imports, and how a user gets it
REQUIREMENTS = {
    "lgpio": ("lgpio", "on Raspberry Pi OS: sudo apt install python3-lgpio (and make the venv "
                       "with --system-site-packages, as tools/deploy_pi.sh does)"),
    "rpigpio": ("RPi.GPIO", "on Raspberry Pi OS: sudo apt install python3-rpi.gpio "
                            "(it does not work on a Pi 5: use ALEX_HAL=lgpio there)"),
    "machine": ("machine", "it exists only on a MicroPython board"),
}


ALTERNATIVES = {
    "rpigpio": "on a Pi 5 (and on any Pi with python3-lgpio) use ALEX_HAL=lgpio; otherwise check "
               "that the user is in the 'gpio' group",
    "lgpio": "check that the user is in the 'gpio' group, or use ALEX_HAL=sim on a desktop",
}


class HalUnavailable(AlexError):
    """The chosen HAL back-end cannot run here (its package is missing)."""


def _environment(name):
    try:
        import os
        return os.getenv(name)
    except (ImportError, AttributeError):
        return None


def default_backend():
    import sys
    if sys.implementation.name == "micropython":
        return "machine"
    return "lgpio"


CONFIG_ENV_VAR = "ALEX_CONFIG"
CONFIG_NAME = "alex.toml"
CONFIG_MAX_BYTES = 1 << 16
ENOENT = 2
ENOTDIR = 20


def config_path():
    """$ALEX_CONFIG, else ~/.config/alex/alex.toml (where the calibration lives too)."""
    chosen = _environment(CONFIG_ENV_VAR)
    if chosen:
        return chosen
    home = _environment("XDG_CONFIG_HOME") or ((_environment("HOME") or ".") + "/.config")
    return home + "/alex/" + CONFIG_NAME


def configured_backend(path=None):
    """[hal] backend = "lgpio" from the config file, or None when the file (or
    the key) is absent. A file that is there but unreadable is an error that
    names it: a robot must not quietly run on the wrong back-end."""
    from shared.errors import ConfigError
    from device.files import read_small_file
    path = path or config_path()
    try:
        text = read_small_file(path, "config file", CONFIG_MAX_BYTES).decode("utf-8")
    except UnicodeError:
        raise ConfigError("config file %s is not UTF-8 text" % path)
    except OSError as error:
        if error.args and error.args[0] in (ENOENT, ENOTDIR):
            return None         # no file: the defaults
        why = getattr(error, "strerror", None) or "OS error %s" % (error.args[0] if error.args else "?")
        raise ConfigError("config file %s cannot be read (%s): fix it, or point %s at another "
                          "file" % (path, why, CONFIG_ENV_VAR))
    from device import tomlite
    try:
        data = tomlite.loads(text)
    except tomlite.TomlError as error:
        raise ConfigError("config file %s is corrupt (%s): fix it, or set %s" % (path, error, ENV_VAR))
    hal = data.get("hal", {})
    backend = hal.get("backend") if isinstance(hal, dict) else None
    if backend is None:
        return None
    if not isinstance(backend, str):
        raise ConfigError("config file %s: [hal] backend must be a string, one of %s"
                          % (path, ", ".join(BACKENDS)))
    return backend


def backend_name(name=None):
    """The back-end to use: the argument (--hal), else $ALEX_HAL, else [hal]
    backend in the config file (config_path()), else the default."""
    chosen = name or _environment(ENV_VAR) or configured_backend() or default_backend()
    chosen = chosen.strip().lower().replace(".", "").replace("-", "")
    if chosen not in BACKENDS:
        raise HalUnavailable("unknown HAL back-end %r: choose one of %s (--hal, %s, or [hal] "
                             "backend in %s)" % (chosen, ", ".join(BACKENDS), ENV_VAR, config_path()))
    return chosen


def require_module(backend, module_name=None):
    """Imports a back-end's package, or says which package is missing and how to get it."""
    module_name = module_name or REQUIREMENTS[backend][0]
    try:
        return __import__(module_name)
    except ImportError:
        raise HalUnavailable(
            "the %s HAL back-end needs the Python package '%s', which is not installed: %s; "
            "on a desktop use %s=sim" % (backend, module_name, REQUIREMENTS[backend][1], ENV_VAR))
    except (RuntimeError, OSError) as error:
        # RPi.GPIO raises RuntimeError on import on a Pi 5 ("Cannot determine SOC
        # peripheral base address") and OSError without /dev/gpiomem access.
        raise HalUnavailable(
            "the %s HAL back-end's package '%s' is installed but cannot run here (%s): %s"
            % (backend, module_name, error, ALTERNATIVES.get(backend, "use %s=sim on a desktop"
                                                              % ENV_VAR)))


def open_hal(name=None, **options):
    backend = backend_name(name)
    if backend == "sim":
        from device.hal.sim import SimHal
        return SimHal(**options)
    if backend == "lgpio":
        from device.hal.lgpio_backend import LgpioHal
        return LgpioHal(**options)
    if backend == "rpigpio":
        from device.hal.rpigpio_backend import RpiGpioHal
        return RpiGpioHal(**options)
    from device.hal.machine_backend import MachineHal
    return MachineHal(**options)
