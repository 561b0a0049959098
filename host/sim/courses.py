"""Terrain courses: a slope under each wheel as a function of the path, the
distance the robot's centre has travelled (mm, signed: reversing goes back).

The twin's terrain is one-dimensional on purpose: the seed's trouble (slowing
uphill, overspeeding downhill, a bump under one wheel) depends on the load on
each wheel along the way, not on where the robot is in the plane. A course is
a list of segments; each adds a slope profile over [start_mm, start_mm +
length_mm) to the left wheel, the right wheel or both. Overlapping segments
add. Outside every segment the ground is flat.

Shapes (both smooth inside the segment, so the load has no steps):
  ramp  the slope eases in over the first ease length (a half cosine over
        min(100 mm, length/4)), holds slope_deg, and eases out at the end.
  bump  a raised-cosine hump (slope_deg > 0) or dip (< 0): height
        h(s) = H (1 - cos(2 pi s / L)) / 2, so the slope is
        atan(tan(peak) sin(2 pi s / L)) with peak slope_deg and
        H = L tan(peak) / pi. A long "bump" under both wheels is a hill.

Built-in courses randomise their details from the seed, deterministically
(random.Random seeded with a string does not depend on PYTHONHASHSEED).
"""
import math
import random
from pathlib import Path

from host.sim.config_file import check_number, read_toml, reject_unknown_keys
from shared.errors import ConfigError

SIDES = ("both", "left", "right")
SHAPES = ("ramp", "bump")
RAMP_EASE_MAX_MM = 100.0
SLOPE_LIMIT_DEG = 45.0       # steeper is a wall, not terrain for a wheeled robot
FLAT_TAIL_MM = 500.0         # flat ground after a built-in course's last feature


class Segment:
    """One slope feature. slope_rad is the held slope (ramp) or the peak slope (bump)."""
    __slots__ = ("start_mm", "length_mm", "slope_rad", "side", "shape", "_end_mm", "_ease_mm",
                 "_tan_peak")

    def __init__(self, start_mm, length_mm, slope_rad, side="both", shape="ramp"):
        self.start_mm = float(start_mm)
        self.length_mm = float(length_mm)
        self.slope_rad = float(slope_rad)
        self.side = side
        self.shape = shape
        self._end_mm = self.start_mm + self.length_mm
        self._ease_mm = min(RAMP_EASE_MAX_MM, self.length_mm / 4.0)
        self._tan_peak = math.tan(self.slope_rad)

    @property
    def height_mm(self):
        """Rise over the segment: the ramp's total rise, or the bump's peak height."""
        if self.shape == "bump":
            return self.length_mm * self._tan_peak / math.pi
        # A ramp's slope profile integrates to (length - ease) at full slope.
        return (self.length_mm - self._ease_mm) * self._tan_peak

    def slope_at(self, path_mm):
        s = path_mm - self.start_mm
        if s < 0.0 or path_mm >= self._end_mm:
            return 0.0
        if self.shape == "bump":
            return math.atan(self._tan_peak * math.sin(2.0 * math.pi * s / self.length_mm))
        ease = self._ease_mm
        to_end = self.length_mm - s
        if s < ease:
            return self.slope_rad * 0.5 * (1.0 - math.cos(math.pi * s / ease))
        if to_end < ease:
            return self.slope_rad * 0.5 * (1.0 - math.cos(math.pi * to_end / ease))
        return self.slope_rad

    def to_dict(self):
        return {"start_mm": self.start_mm, "length_mm": self.length_mm,
                "slope_deg": math.degrees(self.slope_rad), "side": self.side, "shape": self.shape}

    def __repr__(self):
        return ("Segment(start_mm=%g, length_mm=%g, slope_deg=%.2f, side=%r, shape=%r)"
                % (self.start_mm, self.length_mm, math.degrees(self.slope_rad), self.side,
                   self.shape))


class Course:
    """A named terrain: left_slope_rad(path_mm) and right_slope_rad(path_mm),
    positive uphill in the direction of travel."""

    def __init__(self, name, kind, description, segments, length_mm=None):
        self.name = name
        self.kind = kind                  # a built-in's name, or "file"
        self.description = description
        self.segments = tuple(segments)
        self._left = tuple(s for s in self.segments if s.side != "right")
        self._right = tuple(s for s in self.segments if s.side != "left")
        end_mm = max((s.start_mm + s.length_mm for s in self.segments), default=0.0)
        # Where the features end; beyond it (and before 0) the ground is flat.
        self.length_mm = float(end_mm if length_mm is None else max(length_mm, end_mm))

    def left_slope_rad(self, path_mm):
        return _sum_slopes(self._left, path_mm)

    def right_slope_rad(self, path_mm):
        return _sum_slopes(self._right, path_mm)

    def to_dict(self):
        """The course file's shape (load_course reads it back)."""
        return {"name": self.name, "description": self.description,
                "length_mm": self.length_mm, "segment": [s.to_dict() for s in self.segments]}

    def __repr__(self):
        return "Course(%r, kind=%r, %d segments, %g mm)" % (self.name, self.kind,
                                                            len(self.segments), self.length_mm)


def _sum_slopes(segments, path_mm):
    total = 0.0
    for segment in segments:
        total += segment.slope_at(path_mm)
    return total


# ---- built-in courses -------------------------------------------------------

def _flat(rng):
    return [], "level ground"


def _ramp_course(rng, sign):
    start = rng.uniform(150.0, 300.0)
    length = rng.uniform(800.0, 1500.0)
    slope_deg = rng.uniform(6.0, 12.0)
    word = "up" if sign > 0 else "down"
    return ([Segment(start, length, sign * math.radians(slope_deg))],
            "a %.0f mm ramp %s at %.1f deg from %.0f mm" % (length, word, slope_deg, start))


def _hills(rng):
    segments, at = [], rng.uniform(150.0, 300.0)
    for _ in range(rng.randint(2, 4)):
        length = rng.uniform(500.0, 1200.0)
        segments.append(Segment(at, length, math.radians(rng.uniform(6.0, 14.0)), shape="bump"))
        at += length + rng.uniform(150.0, 400.0)
    return segments, "%d smooth hills up and down, peak slopes 6-14 deg" % len(segments)


def _bump(rng, at, side):
    # 80-160 mm: a 10 mm ridge as a 65 mm wheel's centre rides over it (the
    # wheel's radius rounds it off), peak slopes 6-21 deg.
    length = rng.uniform(80.0, 160.0)
    height = rng.uniform(5.0, 10.0)
    return Segment(at, length, math.atan(math.pi * height / length), side, "bump")


def _bumps(rng):
    segments, at = [], rng.uniform(150.0, 300.0)
    side = rng.choice(("left", "right"))
    for _ in range(rng.randint(4, 8)):
        segments.append(_bump(rng, at, side))
        at += segments[-1].length_mm + rng.uniform(150.0, 400.0)
        # Mostly alternating, sometimes the same side twice: one wheel at a time either way.
        if rng.random() < 0.7:
            side = "right" if side == "left" else "left"
    return segments, "%d bumps 5-10 mm high, each under one wheel" % len(segments)


def _maze(rng):
    segments, at = [], rng.uniform(150.0, 300.0)
    features = []
    for _ in range(rng.randint(6, 10)):
        feature = rng.choice(("hill", "up", "down", "bump", "flat"))
        features.append(feature)
        if feature == "hill":
            length = rng.uniform(400.0, 900.0)
            segments.append(Segment(at, length, math.radians(rng.uniform(5.0, 12.0)), shape="bump"))
        elif feature in ("up", "down"):
            length = rng.uniform(300.0, 700.0)
            sign = 1.0 if feature == "up" else -1.0
            segments.append(Segment(at, length, sign * math.radians(rng.uniform(4.0, 10.0))))
        elif feature == "bump":
            segments.append(_bump(rng, at, rng.choice(("left", "right"))))
            length = segments[-1].length_mm
        else:
            length = rng.uniform(200.0, 500.0)
        at += length + rng.uniform(100.0, 300.0)
    return segments, "a mix: " + ", ".join(features)


_BUILDERS = {
    "flat": _flat,
    "up": lambda rng: _ramp_course(rng, 1.0),
    "down": lambda rng: _ramp_course(rng, -1.0),
    "hills": _hills,
    "bumps": _bumps,
    "maze": _maze,
}
COURSE_NAMES = tuple(_BUILDERS)


def make_course(name, seed=0):
    """The built-in course name, its details drawn from seed."""
    builder = _BUILDERS.get(name)
    if builder is None:
        raise ConfigError(f"unknown course {name!r}; use one of {', '.join(COURSE_NAMES)} "
                          "or a course TOML file")
    rng = random.Random(f"alex-course:{name}:{int(seed)}")
    segments, description = builder(rng)
    end_mm = max((s.start_mm + s.length_mm for s in segments), default=2500.0)
    return Course(name, name, description, segments, end_mm + FLAT_TAIL_MM)


def course_from_arg(text, seed=0):
    """--course NAME|FILE: a built-in by name, otherwise a course file."""
    if text in _BUILDERS:
        return make_course(text, seed)
    if not Path(text).exists():
        raise ConfigError(f"no course {text!r}: not a built-in ({', '.join(COURSE_NAMES)}) "
                          "and no such file")
    return load_course(text)


# ---- course files -----------------------------------------------------------

_TOP_KEYS = ("name", "description", "length_mm", "segment")
_SEGMENT_KEYS = ("start_mm", "length_mm", "slope_deg", "height_mm", "side", "shape")


def _number(source, where, key, value, low, high, low_open=False):
    return check_number(source, f"{where} {key}", value, low, high, low_open)


def _segment(source, index, table):
    where = f"segment {index + 1}"
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: {where} must be a table ([[segment]])")
    reject_unknown_keys(source, f"{where}: ", table, _SEGMENT_KEYS, "a segment")
    for key in ("start_mm", "length_mm"):
        if key not in table:
            raise ConfigError(f"{source}: {where} needs {key}")
    start = _number(source, where, "start_mm", table["start_mm"], 0.0, 1e9)
    length = _number(source, where, "length_mm", table["length_mm"], 0.0, 1e9, low_open=True)
    side = table.get("side", "both")
    if side not in SIDES:
        raise ConfigError(f"{source}: {where} side must be one of {', '.join(SIDES)}, got {side!r}")
    shape = table.get("shape", "ramp")
    if shape not in SHAPES:
        raise ConfigError(f"{source}: {where} shape must be one of {', '.join(SHAPES)}, "
                          f"got {shape!r}")
    has_slope, has_height = "slope_deg" in table, "height_mm" in table
    if shape == "ramp" and has_height:
        raise ConfigError(f"{source}: {where}: height_mm is for bumps; give a ramp slope_deg")
    if has_slope == has_height and shape == "bump":
        raise ConfigError(f"{source}: {where}: give a bump either slope_deg (peak) or height_mm")
    if not has_slope and shape == "ramp":
        raise ConfigError(f"{source}: {where} needs slope_deg")
    if has_slope:
        slope_deg = _number(source, where, "slope_deg", table["slope_deg"],
                            -SLOPE_LIMIT_DEG, SLOPE_LIMIT_DEG)
        slope_rad = math.radians(slope_deg)
    else:
        height = table["height_mm"]
        _number(source, where, "height_mm", height, -1e9, 1e9)
        slope_rad = math.atan(math.pi * height / length)
        if abs(math.degrees(slope_rad)) > SLOPE_LIMIT_DEG:
            raise ConfigError(f"{source}: {where}: a {height:g} mm bump over {length:g} mm peaks "
                              f"steeper than {SLOPE_LIMIT_DEG:g} deg; make it longer or lower")
    return Segment(start, length, slope_rad, side, shape)


def load_course(path):
    """A Course from a TOML file (format in docs/twin.md, "## Courses")."""
    source = str(path)
    data = read_toml(path, "course file")
    return course_from_dict(data, source, default_name=Path(path).stem)


def course_from_dict(data, source="course", default_name="course"):
    reject_unknown_keys(source, "", data, _TOP_KEYS, "a course file")
    name = data.get("name", default_name)
    description = data.get("description", "")
    for key, value in (("name", name), ("description", description)):
        if not isinstance(value, str):
            raise ConfigError(f"{source}: {key} must be a string, got {value!r}")
    tables = data.get("segment", [])
    if not isinstance(tables, list):
        raise ConfigError(f"{source}: segments are written [[segment]], one table each")
    segments = [_segment(source, i, t) for i, t in enumerate(tables)]
    length = data.get("length_mm")
    if length is not None:
        length = _number(source, "course", "length_mm", length, 0.0, 1e9)
    return Course(name, "file", description, segments, length)
