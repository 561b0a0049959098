"""A calibration table: reference readings of known colour cards, from which
the default classifier learns its fuzzy sets.

Each colour has one or more readings (r, g, b) in Hz, taken at different
distances; the table carries the dark and white references it was taken
under, so readings from another sensor or another lamp can be compared with
it after calibration. Tab 4.1 is the built-in table; `alex color learn NAME`
records a user's.
"""
from shared.color.features import References, features_of, periods_to_hz, tab41_references
from shared.color.table41 import COLORS, TAB41_PERIODS_US


class ColorTable:
    def __init__(self, references, samples_hz=None):
        self.references = references
        self.samples_hz = {}
        for name in (samples_hz or {}):
            for reading in samples_hz[name]:
                self.add(name, reading)

    def add(self, name, reading_hz):
        if len(reading_hz) < 3:
            raise ValueError("a reading needs r, g and b")
        self.samples_hz.setdefault(name, []).append(tuple(float(x) for x in reading_hz[:3]))

    def colors(self):
        known = [c for c in COLORS if c in self.samples_hz]
        return known + sorted(c for c in self.samples_hz if c not in COLORS)

    def features(self, name):
        return [features_of(s, self.references) for s in self.samples_hz[name]]


def builtin_table():
    """Tab 4.1: both columns of every colour, under Tab 4.1's own references."""
    table = ColorTable(tab41_references())
    for color in COLORS:
        far_us, near_us = TAB41_PERIODS_US[color]
        table.add(color, periods_to_hz(near_us))
        table.add(color, periods_to_hz(far_us))
    return table


def table_from_periods(periods_table_us, white_color="white"):
    """A table shaped like Tab 4.1 ({colour: (far_us, near_us)}), with its own
    white card at the near distance as the white reference."""
    refs = References((0.0, 0.0, 0.0), periods_to_hz(periods_table_us[white_color][1]))
    table = ColorTable(refs)
    for color in periods_table_us:
        far_us, near_us = periods_table_us[color]
        table.add(color, periods_to_hz(near_us))
        table.add(color, periods_to_hz(far_us))
    return table
