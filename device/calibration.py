"""Dark and white reference readings, stored in a small TOML file with the
date, and applied to give normalised intensities, as MD_TCS230 does:

    level = (f - f_dark) / (f_white - f_dark)        per channel, 0 dark .. 1 white

The dark reference is the sensor covered (its dark current plus stray light);
the white reference is a white card at the working distance (2 cm, the near
column of Tab 4.1). Colours a user records with `alex color learn NAME` are
kept in the same file, under [colors.NAME], as raw readings: the file keeps
the references they were taken under.
"""
from shared.color.color_table import ColorTable, builtin_table
from shared.color.classifiers import make_classifier
from shared.color.features import References
from shared.errors import ConfigError

CHANNELS = ("r", "g", "b", "clear")
FILE_NAME = "color_calibration.toml"
ENV_VAR = "ALEX_COLOR_CALIBRATION"


def today():
    import time
    year, month, day = time.localtime()[:3]
    return "%04d-%02d-%02d" % (year, month, day)


def default_path():
    """$ALEX_COLOR_CALIBRATION, else ~/.config/alex/color_calibration.toml."""
    try:
        import os
        chosen = os.getenv(ENV_VAR)
        if chosen:
            return chosen
        home = os.getenv("XDG_CONFIG_HOME") or ((os.getenv("HOME") or ".") + "/.config")
        return home + "/alex/" + FILE_NAME
    except (ImportError, AttributeError):
        return FILE_NAME


class Calibration:
    def __init__(self, dark_hz, white_hz, date=None, scaling_percent=20, learnt=None,
                 white_distance_cm=2.0, path=None):
        self.dark_hz = tuple(float(x) for x in dark_hz)
        self.white_hz = tuple(float(x) for x in white_hz)
        if len(self.dark_hz) != 4 or len(self.white_hz) != 4:
            raise ValueError("a reference has r, g, b and clear")
        for i in range(4):
            if not self.white_hz[i] > self.dark_hz[i]:
                raise ValueError(
                    "the white reference (%.0f Hz) must be brighter than the dark one (%.0f Hz) "
                    "on the %s channel: was the card swapped, or the sensor not covered?"
                    % (self.white_hz[i], self.dark_hz[i], CHANNELS[i]))
        self.date = date or today()
        self.scaling_percent = scaling_percent
        self.white_distance_cm = white_distance_cm
        self.learnt = learnt or {}        # name: [(r_hz, g_hz, b_hz, distance_cm), ...]
        self.path = path

    def references(self):
        return References(self.dark_hz[:3], self.white_hz[:3])

    def normalised(self, hz_rgbc):
        """Each channel between 0 (dark) and 1 (white); may pass 1 nearer than the white card."""
        return tuple((hz_rgbc[i] - self.dark_hz[i]) / (self.white_hz[i] - self.dark_hz[i])
                     for i in range(len(hz_rgbc)))

    def learn(self, name, hz_rgb, distance_cm=0.0):
        self.learnt.setdefault(name, []).append(
            (float(hz_rgb[0]), float(hz_rgb[1]), float(hz_rgb[2]), float(distance_cm)))

    def adopt_learnt(self, older):
        """Takes over the colours learnt under an older calibration. They were
        stored as raw Hz under its references; a card reflects the same fraction
        of the white card whatever lamp or scaling, so each is carried over as the
        same calibrated level under this calibration's references. Returns how
        many colours were kept."""
        from shared.color.features import reexpress
        old_refs, new_refs = older.references(), self.references()
        for name in older.learnt:
            for sample in older.learnt[name]:
                self.learn(name, reexpress(sample[:3], old_refs, new_refs), sample[3])
        return len(older.learnt)

    def color_table(self):
        table = ColorTable(self.references())
        for name in self.learnt:
            for sample in self.learnt[name]:
                table.add(name, sample[:3], sample[3])
        return table

    def classifier(self, name="default"):
        """The classifier for readings taken under this calibration: Tab 4.1
        plus this file's learnt colours, which override Tab 4.1's of the same name."""
        if name == "default":
            return make_classifier(name, [builtin_table(), self.color_table()], self.references())
        return make_classifier(name)

    def to_toml_data(self):
        data = {"calibration": {"date": self.date, "scaling_percent": self.scaling_percent,
                                "white_distance_cm": float(self.white_distance_cm)},
                "dark": {}, "white": {}}
        for i, channel in enumerate(CHANNELS):
            data["dark"][channel + "_hz"] = round(self.dark_hz[i], 3)
            data["white"][channel + "_hz"] = round(self.white_hz[i], 3)
        if self.learnt:
            data["colors"] = {}
            for name in self.learnt:
                samples = self.learnt[name]
                data["colors"][name] = {
                    "r_hz": [round(s[0], 3) for s in samples],
                    "g_hz": [round(s[1], 3) for s in samples],
                    "b_hz": [round(s[2], 3) for s in samples],
                    "distance_cm": [round(s[3], 2) for s in samples]}
        return data


SCALINGS_PERCENT = (2, 20, 100)     # S0/S1 settings a reading can be taken at
REDO = "; run `alex color calibrate` to write a new one"


def _is_number(value):
    return not isinstance(value, bool) and isinstance(value, (int, float))


def _finite(value):
    """float(value) if it is a finite number, else None (a huge int is not finite as a float)."""
    if not _is_number(value):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    if number != number or number in (float("inf"), float("-inf")):
        return None
    return number


def _number(table, key, path, section, low=None, what="a finite number"):
    value = _finite(table.get(key) if isinstance(table, dict) else None)
    if value is None or (low is not None and value < low):
        raise ConfigError("calibration file %s: [%s] %s must be %s%s" % (path, section, key, what, REDO))
    return value


def _number_list(entry, key, path, name, zero_allowed, what, default=None):
    column = entry.get(key, default) if isinstance(entry, dict) else None
    values = [_finite(v) for v in column] if isinstance(column, list) else None
    if not values or any(v is None or v < 0 or (v == 0 and not zero_allowed) for v in values):
        raise ConfigError("calibration file %s: [colors.%s] %s must be a list of %s%s"
                          % (path, name, key, what, REDO))
    return values


def calibration_from_toml_data(data, path):
    for section in ("calibration", "dark", "white"):
        if not isinstance(data.get(section), dict):
            raise ConfigError("calibration file %s has no [%s] table%s" % (path, section, REDO))
    # a dark reading may be 0 Hz (no edge at all when covered)
    dark = [_number(data["dark"], c + "_hz", path, "dark", 0.0, "a finite frequency >= 0 Hz")
            for c in CHANNELS]
    white = [_number(data["white"], c + "_hz", path, "white", 0.0, "a finite frequency > 0 Hz")
             for c in CHANNELS]
    meta = data["calibration"]
    date = meta.get("date")
    if date is not None and not isinstance(date, str):
        raise ConfigError('calibration file %s: [calibration] date must be a string such as '
                          '"2026-12-12"%s' % (path, REDO))
    scaling = _number(meta, "scaling_percent", path, "calibration", None,
                      "one of 2, 20 or 100 (the TCS3200's S0/S1 settings)")
    if scaling not in SCALINGS_PERCENT:
        raise ConfigError("calibration file %s: [calibration] scaling_percent must be one of 2, 20 "
                          "or 100 (the TCS3200's S0/S1 settings), not %r%s" % (path, scaling, REDO))
    white_cm = _number(meta, "white_distance_cm", path, "calibration", 0.0,
                       "a finite distance > 0 cm") if "white_distance_cm" in meta else 2.0
    if not white_cm > 0:
        raise ConfigError("calibration file %s: [calibration] white_distance_cm must be a finite "
                          "distance > 0 cm%s" % (path, REDO))
    learnt = {}
    colors = data.get("colors", {})
    if not isinstance(colors, dict):
        raise ConfigError("calibration file %s: [colors] must hold tables" % path)
    for name in colors:
        columns = [_number_list(colors[name], key, path, name, False, "positive finite frequencies")
                   for key in ("r_hz", "g_hz", "b_hz")]
        distances = _number_list(colors[name], "distance_cm", path, name, True,
                                 "finite distances >= 0 cm", [0.0] * len(columns[0]))
        if not (len(columns[0]) == len(columns[1]) == len(columns[2]) == len(distances)):
            raise ConfigError("calibration file %s: [colors.%s] has lists of different lengths"
                              % (path, name))
        learnt[name] = [(columns[0][i], columns[1][i], columns[2][i], distances[i])
                        for i in range(len(distances))]
    try:
        return Calibration(dark, white, date, int(scaling), learnt, white_cm, path)
    except ValueError as error:
        raise ConfigError("calibration file %s is unusable: %s; run `alex color calibrate` again"
                          % (path, error))


def sensor_calibration(path=None):
    """The calibration for readings of the sensor, by the one rule of
    docs/color.md ("Which calibration"): the file given (--calibration FILE),
    which must load; else the default file, default_path() (which
    $ALEX_COLOR_CALIBRATION moves). The default file may be absent: then None
    (readings are compared with Tab 4.1 as they are, until `alex color
    calibrate` writes it). A file that is there is never skipped: corrupt or
    unreadable, it is an error."""
    if path:
        return load_calibration(path)
    chosen = default_path()
    if _mode(chosen) is None:
        return None
    return load_calibration(chosen)


def load_calibration(path=None):
    from device import tomlite
    path = path or default_path()
    try:
        text = read_small_file(path, "calibration file", MAX_FILE_BYTES).decode("utf-8")
    except UnicodeError:
        raise ConfigError("calibration file %s is not UTF-8 text (is it the right file?): run "
                          "`alex color calibrate` to write a new one, or pass --calibration FILE"
                          % path)
    except OSError as error:
        if error.args and error.args[0] in (EISDIR, EINVAL, EFBIG):
            raise ConfigError("calibration file %s is unusable: %s; pass --calibration FILE"
                              % (path, _os_error_text(error)))
        raise ConfigError("calibration file %s is missing or unreadable: run `alex color "
                          "calibrate` to make it, or pass --calibration FILE" % path)
    try:
        data = tomlite.loads(text)
    except tomlite.TomlError as error:
        raise ConfigError("calibration file %s is corrupt (%s): fix it or run `alex color "
                          "calibrate` to write a new one" % (path, error))
    return calibration_from_toml_data(data, path)


from device.files import (EFBIG, EINVAL, EISDIR, S_IFDIR, S_IFMT, S_IFREG, file_mode as _mode,
                          read_small_file, real_target, write_replacing)

EEXIST = 17
MAX_FILE_BYTES = 1 << 20    # a calibration is a few kB: anything bigger is the wrong file


def _is_directory(path):
    mode = _mode(path)
    return mode is not None and (mode & S_IFMT) == S_IFDIR


def check_target(path, option_hint="--output FILE"):
    """Refuses, before anything is measured or written, a target that is a
    directory or not a regular file."""
    mode = _mode(path)
    if mode is None:
        _check_ancestors(path, option_hint)
        return
    if (mode & S_IFMT) == S_IFDIR:
        raise ConfigError("cannot write the calibration to %s: it is a directory; give a file "
                          "name, such as %s/%s" % (path, path.rstrip("/"), FILE_NAME))
    if (mode & S_IFMT) != S_IFREG:
        raise ConfigError("cannot write the calibration to %s: it is not a regular file (a device, "
                          "fifo or socket); choose a file with %s" % (path, option_hint))


def _check_ancestors(path, option_hint):
    """The nearest folder above path that exists must be a directory: a file
    there (cal.toml/x.toml) could never be made into one."""
    cut = path.rfind("/")
    while cut > 0:
        parent = path[:cut]
        mode = _mode(parent)
        if mode is not None:
            if (mode & S_IFMT) != S_IFDIR:
                raise ConfigError("cannot write the calibration to %s: %s is a file, not a "
                                  "directory; choose another place with %s"
                                  % (path, parent, option_hint))
            return
        cut = parent.rfind("/")


def save_calibration(calibration, path=None, option_hint="--output FILE"):
    """Writes the file through a temporary one renamed over it, so a failed
    write never leaves a half-written calibration (nor the temporary) behind.
    A symlinked path updates the link's target; anything but a regular file
    (or nothing) at the path is refused. `option_hint` is the option that
    chooses another place, named in the error."""
    from device import tomlite
    path = path or calibration.path or default_path()
    check_target(path, option_hint)
    target = real_target(path)
    _make_parent_dirs(target, option_hint)
    text = tomlite.dumps(calibration.to_toml_data(),
                         "ALEX TCS3200 calibration, written by `alex color calibrate` on %s.\n"
                         "Frequencies in Hz at %d %% scaling; see device/calibration.py."
                         % (calibration.date, calibration.scaling_percent))
    try:
        write_replacing(target, text.encode("utf-8"))
    except OSError as error:
        raise ConfigError("cannot write the calibration to %s (%s): choose a writable place "
                          "with %s or $%s" % (path, _os_error_text(error), option_hint, ENV_VAR))
    calibration.path = path
    return path


def _os_error_text(error):
    return getattr(error, "strerror", None) or "OS error %s" % (error.args[0] if error.args else "?")


def _make_parent_dirs(path, option_hint="--output FILE"):
    """mkdir -p of the file's directory: an existing directory is fine, anything
    else in the way (a file, no permission) is an error naming it."""
    import os
    cut = path.rfind("/")
    if cut <= 0:
        return
    parts = path[:cut].split("/")
    current = "" if path.startswith("/") else "."
    for part in parts:
        if not part or part == ".":
            continue
        current = current + "/" + part
        try:
            os.mkdir(current)
        except OSError as error:
            if error.args and error.args[0] == EEXIST and _is_directory(current):
                continue
            if _is_directory(current):      # some ports say EACCES for an existing directory
                continue
            shown = current[2:] if current.startswith("./") else current
            why = "it is a file, not a directory" if error.args and error.args[0] == EEXIST \
                else "cannot make that directory: %s" % _os_error_text(error)
            raise ConfigError("cannot write the calibration to %s: %s, %s; choose another place "
                              "with %s or $%s" % (path, shown, why, option_hint, ENV_VAR))


def backup_calibration(path):
    """Keeps the existing file as PATH.bak (written as the calibration is, so a
    full disk leaves the old .bak, never an empty one); returns that path, or
    None when there is no file. An old file that is there but cannot be read
    is an error: the promise is that a recalibration is never a loss."""
    if _mode(path) is None:
        return None
    backup = path + ".bak"
    try:
        old = read_small_file(path, "calibration file", 16 * MAX_FILE_BYTES)
    except OSError as error:
        raise ConfigError("cannot keep a copy of %s as %s: it cannot be read (%s); nothing was "
                          "written: fix its permissions, move it away, or choose another file "
                          "with --output FILE" % (path, backup, _os_error_text(error)))
    try:
        write_replacing(backup, old)    # a planted PATH.bak symlink is replaced, not followed
    except OSError as error:
        raise ConfigError("cannot keep a copy of %s as %s (%s): nothing was written"
                          % (path, backup, _os_error_text(error)))
    return backup


def measure_reference(sensor, samples=5):
    """The median of several full readings: one (r, g, b, clear) in Hz."""
    from device.tcs3200 import hz_tuple, median
    readings = [hz_tuple(sensor.read()) for _ in range(samples)]
    return tuple(median([r[i] for r in readings]) for i in range(4))
