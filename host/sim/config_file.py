"""Reading the twin's TOML files (parameters, courses) and checking their
numbers, so both kinds of file fail the same way: a ConfigError that names
the file, the key and the accepted range."""
import math

try:
    import tomllib
except ImportError:          # Python 3.10: the tomli backport (a project dependency)
    import tomli as tomllib

from device.files import read_small_file
from shared.errors import ConfigError


MAX_FILE_BYTES = 1 << 20     # a parameter or course file is a few kB: more is the wrong file


def read_toml(path, what):
    """The parsed file; what names the kind of file for the error message.
    The read is bounded (device.files.read_small_file: /dev/zero, a fifo or a
    huge file is refused), and a file that is not UTF-8 is named, not a
    traceback."""
    try:
        data = read_small_file(str(path), what, MAX_FILE_BYTES)
    except OSError as e:
        raise ConfigError(f"cannot read the {what} {path}: {e.strerror or e}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise ConfigError(f"the {what} {path} is not UTF-8 text (byte 0x{data[e.start]:02x} "
                          f"on line {line}): is it the right file?") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path} is not valid TOML: {e}") from None


def check_number(source, key, value, low, high, low_open=False, integer=False):
    """value as a float (an int with integer=True) in [low, high], or (low, high]
    with low_open; key is how the message names it, e.g. "[motor] resistance_ohm"."""
    # bool is an int in Python; a TOML true is never a number here.
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            (integer and not isinstance(value, int)):
        what = "an integer" if integer else "a number"
        raise ConfigError(f"{source}: {key} must be {what}, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{source}: {key} must be finite, got {value!r}")
    if value > high or value < low or (low_open and value == low):
        raise ConfigError(f"{source}: {key} = {value!r} is out of range; use a value in "
                          f"{'(' if low_open else '['}{low:g}, {high:g}]")
    return int(value) if integer else float(value)


def reject_unknown_keys(source, where, table, allowed, what):
    """A ConfigError for the first key of table not in allowed: "<where>unknown
    key 'x'; <what> takes a, b, c"."""
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ConfigError(f"{source}: {where}unknown key {unknown[0]!r}; {what} takes "
                          f"{', '.join(allowed)}")
