"""A calibration table: reference readings of known colour cards, from which
the default classifier learns its fuzzy sets.

Each colour has one or more readings (r, g, b) in Hz, taken at different
distances; the table carries the dark and white references it was taken
under, so readings from another sensor or another lamp can be compared with
it after calibration. Tab 4.1 is the built-in table; `alex color learn NAME`
records a user's.
"""
from shared.color.features import References, features_of, periods_to_hz, tab41_references
from shared.color.table41 import COLORS, FAR_CM, NEAR_CM, TAB41_PERIODS_US


class ColorTable:
    def __init__(self, references, samples_hz=None):
        self.references = references
        self.samples_hz = {}
        self.distances_cm = {}      # name: [distance or None per sample]
        for name in (samples_hz or {}):
            for reading in samples_hz[name]:
                self.add(name, reading)

    def add(self, name, reading_hz, distance_cm=None):
        """distance_cm: how far the card was (None or <= 0: not recorded). With
        two or more distances the classifier knows where along the card's path
        each reading lies, not only their order."""
        if len(reading_hz) < 3:
            raise ValueError("a reading needs r, g and b")
        self.samples_hz.setdefault(name, []).append(tuple(float(x) for x in reading_hz[:3]))
        known = distance_cm is not None and distance_cm > 0
        self.distances_cm.setdefault(name, []).append(float(distance_cm) if known else None)

    def samples(self, name):
        """[(distance_cm or None, (r, g, b) Hz)] of one colour."""
        return list(zip(self.distances_cm[name], self.samples_hz[name]))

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
        table.add(color, periods_to_hz(near_us), NEAR_CM)
        table.add(color, periods_to_hz(far_us), FAR_CM)
    return table


def table_from_periods(periods_table_us, white_color="white"):
    """A table shaped like Tab 4.1 ({colour: (far_us, near_us)}), with its own
    white card at the near distance as the white reference."""
    refs = References((0.0, 0.0, 0.0), periods_to_hz(periods_table_us[white_color][1]))
    table = ColorTable(refs)
    for color in periods_table_us:
        far_us, near_us = periods_table_us[color]
        table.add(color, periods_to_hz(near_us), NEAR_CM)
        table.add(color, periods_to_hz(far_us), FAR_CM)
    return table
