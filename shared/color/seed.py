"""The seed report's colour classifiers, faithfully (Ch. 4.2), and what is
wrong with them (Ch. 4.3). Kept to compare against, not to use on a robot.

SeedClassifier (Figs 4.2-4.4): per colour and per channel a triangle on the
Tab 4.1 value (the period in µs, which the seed calls "intensity"): its base
spans that colour's near-to-far range widened by a margin each side, its peak
lies midway. A colour's firing strength is the min over R, G and B; the answer
is the argmax (first in table order on a tie, as an argmax takes it). When no
triangle fires at all the seed has no answer, and we return "unknown".

SeedRuleClassifier (Tab 4.2): LOW/MED/HIGH on each channel, three evenly
spaced sets over the channel's Tab 4.1 range; the seven rules AND (min) their
three levels; argmax. The axis is light intensity (Hz, brighter = HIGH): the
only reading under which the seed's "LOW, LOW, LOW is black" holds.
"""
from shared.color.result import ColorResult, UNKNOWN
from shared.color.table41 import (COLORS, LEVEL_NAMES, TAB41_PERIODS_US,
                                  TAB42_RULES, CHANNELS)

from shared.color.features import US_PER_S
MARGIN_FRACTION = 0.1   # base widened by 10 % of the colour's span each side


def triangle(x, left, peak, right):
    if x <= left or x >= right:
        return 0.0
    if x <= peak:
        return (x - left) / (peak - left)
    return (right - x) / (right - peak)


def shoulder_left(x, top, bottom):
    """1 up to `top`, falling to 0 at `bottom` (top < bottom)."""
    if x <= top:
        return 1.0
    if x >= bottom:
        return 0.0
    return (bottom - x) / (bottom - top)


class ReadingsByMean:
    """The seed's classifiers have no likelihood to fuse readings with: several
    readings of one card are classified as their per-channel geometric mean."""

    def classify_readings_hz(self, readings_hz):
        n = len(readings_hz)
        if not n:
            raise ValueError("at least one reading is needed")
        mean = [1.0, 1.0, 1.0]
        for hz in readings_hz:
            for i in range(3):
                mean[i] *= hz[i] ** (1.0 / n)
        return self.classify_hz(mean[0], mean[1], mean[2])


def argmax_result(memberships, order):
    best, best_degree = UNKNOWN, 0.0
    for name in order:
        if memberships[name] > best_degree:
            best, best_degree = name, memberships[name]
    return ColorResult(best, best_degree, memberships)


class SeedClassifier(ReadingsByMean):
    name = "seed"

    def __init__(self, periods_table_us=None, margin_fraction=MARGIN_FRACTION):
        table = periods_table_us or TAB41_PERIODS_US
        self.colors = tuple(c for c in COLORS if c in table)
        self.triangles = {}
        for color in self.colors:
            far_us, near_us = table[color]
            sets = []
            for i in range(3):
                low, high = min(far_us[i], near_us[i]), max(far_us[i], near_us[i])
                margin = margin_fraction * (high - low)
                sets.append((low - margin, (low + high) / 2, high + margin))
            self.triangles[color] = tuple(sets)

    def classify_periods_us(self, r_us, g_us, b_us):
        periods = (r_us, g_us, b_us)
        memberships = {}
        for color in self.colors:
            degree = 1.0
            for i in range(3):
                left, peak, right = self.triangles[color][i]
                degree = min(degree, triangle(periods[i], left, peak, right))
            memberships[color] = degree
        return argmax_result(memberships, self.colors)

    def classify_hz(self, r_hz, g_hz, b_hz):
        return self.classify_periods_us(US_PER_S / r_hz, US_PER_S / g_hz, US_PER_S / b_hz)


def channel_ranges_hz(periods_table_us=None):
    """Per channel, (lowest, highest) frequency over every reading of the table."""
    table = periods_table_us or TAB41_PERIODS_US
    ranges = []
    for i in range(3):
        values = [US_PER_S / row[j][i] for row in table.values() for j in (0, 1)]
        ranges.append((min(values), max(values)))
    return ranges


class SeedRuleClassifier(ReadingsByMean):
    name = "seed-rules"

    def __init__(self, periods_table_us=None, rules=None):
        self.rules = rules or TAB42_RULES
        self.colors = tuple(c for c in COLORS if c in self.rules)
        self.ranges_hz = channel_ranges_hz(periods_table_us)

    def levels_hz(self, channel_index, value_hz):
        """(LOW, MED, HIGH) degrees of one channel's frequency."""
        low_hz, high_hz = self.ranges_hz[channel_index]
        mid_hz = (low_hz + high_hz) / 2
        return (shoulder_left(value_hz, low_hz, mid_hz),
                triangle(value_hz, low_hz, mid_hz, high_hz) if low_hz < value_hz < high_hz
                else 0.0,
                shoulder_left(-value_hz, -high_hz, -mid_hz))

    def classify_hz(self, r_hz, g_hz, b_hz):
        levels = (self.levels_hz(0, r_hz), self.levels_hz(1, g_hz), self.levels_hz(2, b_hz))
        memberships = {}
        for color in self.colors:
            rule = self.rules[color]
            memberships[color] = min(levels[i][rule[i]] for i in range(3))
        return argmax_result(memberships, self.colors)

    def classify_periods_us(self, r_us, g_us, b_us):
        return self.classify_hz(US_PER_S / r_us, US_PER_S / g_us, US_PER_S / b_us)


def matrix_rank(rows):
    """Rank over the rationals, by fraction-free elimination on integers."""
    m = [list(r) for r in rows]
    rank, cols = 0, len(m[0]) if m else 0
    for col in range(cols):
        pivot = None
        for r in range(rank, len(m)):
            if m[r][col] != 0:
                pivot = r
                break
        if pivot is None:
            continue
        m[rank], m[pivot] = m[pivot], m[rank]
        for r in range(len(m)):
            if r != rank and m[r][col] != 0:
                f, p = m[r][col], m[rank][col]
                m[r] = [p * m[r][k] - f * m[rank][k] for k in range(cols)]
        rank += 1
    return rank


def tab42_matrix(rules=None):
    """Tab 4.2 as the seed's 7 x 9 0/1 matrix (R LOW..HIGH, G ..., B ...)."""
    rules = rules or TAB42_RULES
    return [[1 if rules[c][ch] == lvl else 0 for ch in range(3) for lvl in range(3)]
            for c in COLORS]


def tab42_inconsistencies(periods_table_us=None, rules=None):
    """What Tab 4.2 says that Tab 4.1 (its own data) contradicts. Returns a
    dict of findings, each computed from the two tables:

    rank                 rank of the 7 x 9 matrix (the seed's 4.3 says 6)
    distinct_rules       how many different rows it has (6: what 4.3 counted)
    identical_rules      pairs of colours no rule can tell apart
    unused_levels        (channel, level) that no colour uses
    order_violations     (channel, dimmer colour, its level, brighter colour,
                          its level): a colour marked a higher level on a
                          channel than one that is brighter there at every
                          distance of Tab 4.1
    same_level_disjoint  (channel, level, colour a, colour b): marked the same
                          level though their Tab 4.1 ranges do not even overlap
    """
    table = periods_table_us or TAB41_PERIODS_US
    rules = rules or TAB42_RULES
    colors = [c for c in COLORS if c in rules]
    ranges = {}
    for c in colors:
        far_us, near_us = table[c]
        ranges[c] = [(US_PER_S / far_us[i], US_PER_S / near_us[i]) for i in range(3)]
    identical = [(a, b) for i, a in enumerate(colors) for b in colors[i + 1:]
                 if rules[a] == rules[b]]
    used = set((ch, rules[c][ch]) for c in colors for ch in range(3))
    unused = [(CHANNELS[ch], LEVEL_NAMES[lvl]) for ch in range(3) for lvl in range(3)
              if (ch, lvl) not in used]
    order, disjoint = [], []
    for ch in range(3):
        for a in colors:
            for b in colors:
                lo_a, hi_a = ranges[a][ch]
                lo_b, hi_b = ranges[b][ch]
                if hi_a < lo_b and rules[a][ch] > rules[b][ch]:
                    order.append((CHANNELS[ch], a, LEVEL_NAMES[rules[a][ch]],
                                  b, LEVEL_NAMES[rules[b][ch]]))
                if (colors.index(a) < colors.index(b) and rules[a][ch] == rules[b][ch]
                        and (hi_a < lo_b or hi_b < lo_a)):
                    disjoint.append((CHANNELS[ch], LEVEL_NAMES[rules[a][ch]], a, b))
    distinct = len(set(tuple(rules[c]) for c in colors))
    return {"rank": matrix_rank(tab42_matrix(rules)), "distinct_rules": distinct,
            "identical_rules": identical,
            "unused_levels": unused, "order_violations": order,
            "same_level_disjoint": disjoint}
