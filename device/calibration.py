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

    def color_table(self):
        table = ColorTable(self.references())
        for name in self.learnt:
            for sample in self.learnt[name]:
                table.add(name, sample[:3])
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


def _number(table, key, path, section):
    value = table.get(key) if isinstance(table, dict) else None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError("calibration file %s: [%s] %s must be a number; run `alex color "
                          "calibrate` to write a new one" % (path, section, key))
    return float(value)


def calibration_from_toml_data(data, path):
    for section in ("calibration", "dark", "white"):
        if not isinstance(data.get(section), dict):
            raise ConfigError("calibration file %s has no [%s] table; run `alex color calibrate` "
                              "to write a new one" % (path, section))
    dark = [_number(data["dark"], c + "_hz", path, "dark") for c in CHANNELS]
    white = [_number(data["white"], c + "_hz", path, "white") for c in CHANNELS]
    meta = data["calibration"]
    date = meta.get("date") if isinstance(meta.get("date"), str) else None
    scaling = int(_number(meta, "scaling_percent", path, "calibration"))
    white_cm = _number(meta, "white_distance_cm", path, "calibration") \
        if "white_distance_cm" in meta else 2.0
    learnt = {}
    colors = data.get("colors", {})
    if not isinstance(colors, dict):
        raise ConfigError("calibration file %s: [colors] must hold tables" % path)
    for name in colors:
        entry = colors[name]
        columns = []
        for key in ("r_hz", "g_hz", "b_hz"):
            column = entry.get(key) if isinstance(entry, dict) else None
            if not isinstance(column, list) or not column or not all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0 for v in column):
                raise ConfigError("calibration file %s: [colors.%s] %s must be a list of positive "
                                  "frequencies" % (path, name, key))
            columns.append(column)
        distances = entry.get("distance_cm", [0.0] * len(columns[0]))
        if not (len(columns[0]) == len(columns[1]) == len(columns[2]) == len(distances)):
            raise ConfigError("calibration file %s: [colors.%s] has lists of different lengths"
                              % (path, name))
        learnt[name] = [(float(columns[0][i]), float(columns[1][i]), float(columns[2][i]),
                         float(distances[i])) for i in range(len(distances))]
    try:
        return Calibration(dark, white, date, scaling, learnt, white_cm, path)
    except ValueError as error:
        raise ConfigError("calibration file %s is unusable: %s; run `alex color calibrate` again"
                          % (path, error))


def load_calibration(path=None):
    from device import tomlite
    path = path or default_path()
    try:
        with open(path) as handle:
            text = handle.read()
    except OSError:
        raise ConfigError("calibration file %s is missing or unreadable: run `alex color "
                          "calibrate` to make it, or pass --calibration FILE" % path)
    try:
        data = tomlite.loads(text)
    except tomlite.TomlError as error:
        raise ConfigError("calibration file %s is corrupt (%s): fix it or run `alex color "
                          "calibrate` to write a new one" % (path, error))
    except UnicodeError:
        raise ConfigError("calibration file %s is not text: run `alex color calibrate`" % path)
    return calibration_from_toml_data(data, path)


def save_calibration(calibration, path=None):
    from device import tomlite
    path = path or calibration.path or default_path()
    _make_parent_dirs(path)
    text = tomlite.dumps(calibration.to_toml_data(),
                         "ALEX TCS3200 calibration, written by `alex color calibrate` on %s.\n"
                         "Frequencies in Hz at %d %% scaling; see device/calibration.py."
                         % (calibration.date, calibration.scaling_percent))
    temporary = path + ".tmp"
    with open(temporary, "w") as handle:
        handle.write(text)
    import os
    os.rename(temporary, path)    # never leave a half-written file behind
    calibration.path = path
    return path


def _make_parent_dirs(path):
    import os
    cut = path.rfind("/")
    if cut <= 0:
        return
    parts = path[:cut].split("/")
    current = "" if path.startswith("/") else "."
    for part in parts:
        if not part:
            continue
        current = current + "/" + part
        try:
            os.mkdir(current)
        except OSError:
            pass


def measure_reference(sensor, samples=5):
    """The median of several full readings: one (r, g, b, clear) in Hz."""
    from device.tcs3200 import hz_tuple, median
    readings = [hz_tuple(sensor.read()) for _ in range(samples)]
    return tuple(median([r[i] for r in readings]) for i in range(4))
