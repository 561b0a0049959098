"""Gains between the operator's units (floats, a switch for fuzzy) and the
wire's (Q16.16, 0/1), and the one parser for an on/off switch."""
import math

from shared.fixed import ONE_Q16
from shared.protocol import messages as m

from host.link.errors import OutOfRange

GAIN_NAMES = tuple(n[:-4] if n.endswith("_q16") else n for n in m.BY_NAME["SET_GAINS"].field_names)
SWITCH_ON = ("1", "on", "true", "yes")
SWITCH_OFF = ("0", "off", "false", "no")


def parse_switch(value):
    """True or False for a switch given as a bool, 0/1, or a word (1/0,
    on/off, true/false, yes/no, in any case); None when it is none of these."""
    if value is True or value is False:
        return value
    if isinstance(value, int):
        return {0: False, 1: True}.get(value)
    if isinstance(value, str):
        word = value.strip().lower()
        if word in SWITCH_ON:
            return True
        if word in SWITCH_OFF:
            return False
    return None


def gains_from_wire(fields):
    result = {}
    for name, value in fields.items():
        if name.endswith("_q16"):
            result[name[:-4]] = value / ONE_Q16
        else:
            result[name] = bool(value)
    return result


def gain_to_q16(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise OutOfRange("gain %s must be a number, got %r" % (name, value)) from None
    if not math.isfinite(value) or abs(value) * ONE_Q16 > 2 ** 40:
        raise OutOfRange("gain %s must be a finite number, got %r" % (name, value))
    return int(round(value * ONE_Q16))


def switch_to_wire(name, value):
    on = parse_switch(value)
    if on is None:
        raise OutOfRange("gain %s is a switch: on or off, got %r" % (name, value))
    return 1 if on else 0


def gains_to_wire(current, changes):
    """The SET_GAINS values: `changes` (by name without _q16) over `current`
    (the wire fields, as GET_GAINS gives them)."""
    spec = m.BY_NAME["SET_GAINS"]
    unknown = [k for k in changes if k not in GAIN_NAMES]
    if unknown:
        raise OutOfRange("unknown gain %s: known are %s" % (", ".join(unknown), ", ".join(GAIN_NAMES)))
    values = []
    for wire_name, name in zip(spec.field_names, GAIN_NAMES):
        if name not in changes:
            values.append(current[wire_name])
        elif wire_name.endswith("_q16"):
            values.append(gain_to_q16(name, changes[name]))
        else:
            values.append(switch_to_wire(name, changes[name]))
    bad = spec.out_of_range(values)
    if bad >= 0:
        field = spec.fields[bad]
        raise OutOfRange("gain %s out of range %g..%g" % (
            GAIN_NAMES[bad], field[m.FIELD_MIN] / ONE_Q16, field[m.FIELD_MAX] / ONE_Q16))
    return tuple(values)
