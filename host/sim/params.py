"""The twin's parameters: defaults from default_params.toml, overridden by a
user's TOML file key by key.

Every key has a type and a range here, next to its field, so a typo, a
string where a number belongs, a NaN or a negative mass is a ConfigError that
names the file, the key and what to do, rather than a plant that silently
misbehaves. The defaults file must hold exactly the fields below (a test
checks it), so the two cannot drift apart.
"""
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from host.sim.config_file import check_number, read_toml, reject_unknown_keys
from shared.errors import ConfigError

DEFAULT_PARAMS_PATH = Path(__file__).with_name("default_params.toml")


def _num(low, high, low_open=False):
    """A float field in [low, high] ((low, high] with low_open)."""
    return field(metadata={"type": float, "low": low, "high": high, "low_open": low_open})


def _int(low, high):
    return field(metadata={"type": int, "low": low, "high": high, "low_open": False})


def _choice(*choices):
    return field(metadata={"type": str, "choices": choices})


def _bool():
    return field(metadata={"type": bool})


@dataclass(frozen=True)
class MotorParams:
    """A PMDC gear motor referred to the wheel (after the gearbox)."""
    resistance_ohm: float = _num(0.0, 1000.0, low_open=True)
    ke_v_s_per_rad: float = _num(0.0, 100.0, low_open=True)
    gear_efficiency: float = _num(0.0, 1.0, low_open=True)
    gear_ratio: float = _num(1.0, 10000.0)
    rotor_inertia_kg_m2: float = _num(0.0, 1.0)
    coulomb_n_m: float = _num(0.0, 100.0)
    stiction_n_m: float = _num(0.0, 100.0)
    viscous_n_m_s_per_rad: float = _num(0.0, 100.0)
    mismatch_fraction: float = _num(-0.5, 0.5)

    @property
    def kt_n_m_per_a(self):
        """Torque at the wheel per amp. The rotor's own Kt equals its Ke in SI
        units; the gearbox multiplies both by the ratio but passes only
        gear_efficiency of the torque."""
        return self.gear_efficiency * self.ke_v_s_per_rad


@dataclass(frozen=True)
class DriverParams:
    """A DRV8833-class H-bridge."""
    on_resistance_ohm: float = _num(0.0, 100.0)
    deadband_pwm: int = _int(0, 254)
    zero_pwm: str = _choice("brake", "coast")


@dataclass(frozen=True)
class BatteryParams:
    open_circuit_v: float = _num(0.0, 50.0, low_open=True)
    internal_resistance_ohm: float = _num(0.0, 100.0)
    quiescent_current_a: float = _num(0.0, 10.0)


@dataclass(frozen=True)
class BodyParams:
    mass_kg: float = _num(0.0, 1000.0, low_open=True)
    yaw_inertia_kg_m2: float = _num(0.0, 1000.0, low_open=True)
    wheel_diameter_mm: float = _num(1.0, 10000.0)
    track_mm: float = _num(1.0, 10000.0)
    wheel_inertia_kg_m2: float = _num(0.0, 100.0)
    caster_load_fraction: float = _num(0.0, 0.9)
    wheel_rolling_coefficient: float = _num(0.0, 1.0)
    caster_rolling_coefficient: float = _num(0.0, 1.0)
    gravity_m_s2: float = _num(0.0, 100.0)


@dataclass(frozen=True)
class EncoderParams:
    ticks_per_rev: int = _int(1, 1 << 20)
    noise_ticks_std: float = _num(0.0, 100.0)
    slip_fraction_per_rad: float = _num(0.0, 100.0)
    random_phase: bool = _bool()


@dataclass(frozen=True)
class WiringParams:
    """How the motors and encoders are wired to the Uno, against docs/firmware.md's
    table: all false is a robot wired as documented. A student without a robot
    can set one to practise the bring-up check (the console's `check`)."""
    left_motor_reversed: bool = _bool()      # a positive PWM turns the left wheel backward
    right_motor_reversed: bool = _bool()
    left_encoder_reversed: bool = _bool()    # the left encoder counts down going forward
    right_encoder_reversed: bool = _bool()
    encoders_swapped: bool = _bool()         # the left encoder on the right's pins and back

    @property
    def as_documented(self):
        return not (self.left_motor_reversed or self.right_motor_reversed
                    or self.left_encoder_reversed or self.right_encoder_reversed
                    or self.encoders_swapped)


@dataclass(frozen=True)
class SimParams:
    # The issue asks for >= 1 kHz; below 10 us a step would only cost time.
    dt_s: float = _num(1e-5, 0.001)


@dataclass(frozen=True)
class TwinParams:
    motor: MotorParams
    driver: DriverParams
    battery: BatteryParams
    body: BodyParams
    encoder: EncoderParams
    wiring: WiringParams
    sim: SimParams


_GROUP_CLASSES = {"motor": MotorParams, "driver": DriverParams, "battery": BatteryParams,
                  "body": BodyParams, "encoder": EncoderParams, "wiring": WiringParams,
                  "sim": SimParams}
GROUPS = tuple(_GROUP_CLASSES)


def _check_value(source, group, spec, value):
    """value, converted to the field's type, or a ConfigError saying why not."""
    key = f"[{group}] {spec.name}"
    meta = spec.metadata
    kind = meta["type"]
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{source}: {key} must be true or false, got {value!r}")
        return value
    if kind is str:
        if value not in meta["choices"]:
            raise ConfigError(f"{source}: {key} must be one of "
                              f"{', '.join(repr(c) for c in meta['choices'])}, got {value!r}")
        return value
    return check_number(source, key, value, meta["low"], meta["high"], meta["low_open"],
                        integer=kind is int)


def _merge(base, data, source, require_all):
    """base's groups with data's values laid over them, checked."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected tables of parameters")
    unknown = sorted(set(data) - set(GROUPS))
    if unknown:
        raise ConfigError(f"{source}: unknown table [{unknown[0]}]; the twin's tables are "
                          f"{', '.join('[%s]' % g for g in GROUPS)}")
    merged = {}
    for group, cls in _GROUP_CLASSES.items():
        table = data.get(group, {})
        if not isinstance(table, dict):
            raise ConfigError(f"{source}: {group} must be a table, [{group}]")
        specs = {f.name: f for f in fields(cls)}
        reject_unknown_keys(source, f"[{group}] ", table, specs, f"[{group}]")
        values = {} if base is None else {name: getattr(getattr(base, group), name)
                                          for name in specs}
        for name, value in table.items():
            values[name] = _check_value(source, group, specs[name], value)
        if require_all:
            missing = [name for name in specs if name not in values]
            if missing:
                raise ConfigError(f"{source}: [{group}] is missing {', '.join(missing)}")
        merged[group] = cls(**values)
    params = TwinParams(**merged)
    _check_consistency(params, source)
    return params


def _check_consistency(params, source):
    """Relations between keys that no single range can express."""
    m = params.motor
    if m.stiction_n_m < m.coulomb_n_m:
        raise ConfigError(f"{source}: [motor] stiction_n_m ({m.stiction_n_m:g}) is below "
                          f"coulomb_n_m ({m.coulomb_n_m:g}); breakaway needs at least the "
                          "sliding friction, so raise stiction_n_m or lower coulomb_n_m")


_defaults = None


def default_params():
    """The defaults file, read and checked once."""
    global _defaults
    if _defaults is None:
        data = read_toml(DEFAULT_PARAMS_PATH, "twin parameter file")
        _defaults = _merge(None, data, DEFAULT_PARAMS_PATH, True)
    return _defaults


def load_params(path=None):
    """TwinParams: the defaults, with the keys of the TOML file at path (if any)
    laid over them. Raises ConfigError naming the file and key."""
    if path is None:
        return default_params()
    return _merge(default_params(), read_toml(path, "twin parameter file"), path, False)


def with_overrides(params, overrides, source="overrides"):
    """params with {group: {key: value}} laid over it, checked as a file is:
    for tests and tuning scripts that vary a parameter or two."""
    return _merge(params, overrides, source, False)


def params_to_dict(params):
    """{group: {key: value}}: the TOML file's shape, for traces and reports."""
    return {group: {f.name: getattr(getattr(params, group), f.name)
                    for f in fields(_GROUP_CLASSES[group])} for group in GROUPS}


__all__ = ["TwinParams", "MotorParams", "DriverParams", "BatteryParams", "BodyParams",
           "EncoderParams", "SimParams", "DEFAULT_PARAMS_PATH", "default_params",
           "load_params", "with_overrides", "params_to_dict", "replace"]
