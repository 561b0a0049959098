"""Wiring a TCS3200 to a HAL, in one place the CLI, the service and the twin share.

Default wiring (BCM numbers; change with ALEX_TCS3200_PINS="s0,s1,s2,s3,out"
or the pins argument): S0=GPIO17, S1=GPIO27, S2=GPIO22, S3=GPIO23, OUT=GPIO24,
OE to GND, VCC to 3.3 V (the Pi's GPIO are not 5 V tolerant).
"""
from shared.errors import ConfigError

from device.hal import open_hal
from device.tcs3200 import TCS3200

DEFAULT_PINS = {"s0": 17, "s1": 27, "s2": 22, "s3": 23, "out": 24}
PIN_ORDER = ("s0", "s1", "s2", "s3", "out")
PINS_ENV_VAR = "ALEX_TCS3200_PINS"


def parse_pins(text):
    """"17,27,22,23,24" (s0,s1,s2,s3,out) -> a pins dict."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 5 or not all(p.isdigit() for p in parts):
        raise ConfigError("TCS3200 pins must be five GPIO numbers s0,s1,s2,s3,out such as "
                          "17,27,22,23,24, not %r" % text)
    numbers = [int(p) for p in parts]
    if len(set(numbers)) != 5:
        raise ConfigError("TCS3200 pins must be five different GPIOs, not %r" % text)
    return dict(zip(PIN_ORDER, numbers))


def configured_pins(pins=None):
    if pins:
        return parse_pins(pins) if isinstance(pins, str) else dict(pins)
    try:
        import os
        text = os.getenv(PINS_ENV_VAR)
    except (ImportError, AttributeError):
        text = None
    return parse_pins(text) if text else dict(DEFAULT_PINS)


def open_sensor(hal_name=None, pins=None, scene=None, scaling_percent=20, hal_options=None):
    """(hal, sensor, sim): sim is the SimTCS3200 (to move its scene) on the sim
    back-end, else None."""
    pins = configured_pins(pins)
    hal = open_hal(hal_name, **(hal_options or {}))
    try:
        sim = None
        if hal.name == "sim":
            from device.hal.sim_tcs3200 import SimScene, SimTCS3200
            sim = SimTCS3200(hal, scene=scene or SimScene(), **pins)
        sensor = TCS3200(hal, scaling_percent=scaling_percent, **pins)
    except Exception:
        hal.close()          # a pin that could not be claimed must not keep the others
        raise
    return hal, sensor, sim
