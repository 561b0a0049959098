"""The seed's fuzzy self-tuning rules (report Ch. 3, Tab 3.1-3.3), exactly.

Rows are E from NB to PB, columns EC from NB to PB. Tab 3.2 (dKi) is the
seed's own table, which differs from the textbook table that many public
fuzzy-PID repositories copy; Tab 3.1 (dKp) and Tab 3.3 (dKd) agree with it.

The report shows its membership functions only as figures (Fig 3.2-3.6), so
the sets are MATLAB's default 7-set partition of [-3, 3]: triangles one unit
apart whose half-width is one unit, the end sets' outer feet lying outside
the range (NB = trimf [-4 -3 -2]). Any two neighbours then sum to 1, and at
each of the 49 grid points (E, EC) in {-3..3}^2 exactly one rule fires.
"""
from shared.fuzzy.system import FuzzySystem, Rule, Variable
from shared.fuzzy.terms import Term

SET_NAMES = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
UNIVERSE = (-3.0, 3.0)
BUILTIN_NAME = "seed-fuzzy-pid"
INPUT_NAMES = ("E", "EC")
OUTPUT_NAMES = ("dKp", "dKi", "dKd")

# Tab 3.1  E - EC - Kp rules
DKP_TABLE = (
    ("PB", "PB", "PM", "PM", "PS", "ZO", "ZO"),
    ("PB", "PB", "PM", "PS", "PS", "ZO", "NS"),
    ("PM", "PM", "PM", "PS", "ZO", "NS", "NS"),
    ("PM", "PM", "PS", "ZO", "NS", "NM", "NM"),
    ("PS", "PS", "ZO", "NS", "NS", "NM", "NM"),
    ("PS", "ZO", "NS", "NM", "NM", "NM", "NB"),
    ("ZO", "ZO", "NM", "NM", "NM", "NB", "NB"),
)

# Tab 3.2  E - EC - Ki rules (the seed's, not the textbook's)
DKI_TABLE = (
    ("NB", "NB", "NB", "NB", "NM", "ZO", "ZO"),
    ("NB", "NB", "NB", "NB", "NM", "ZO", "ZO"),
    ("NM", "NM", "NM", "NM", "ZO", "PS", "PS"),
    ("NM", "NM", "NS", "ZO", "PS", "PM", "PM"),
    ("NS", "NS", "ZO", "PM", "PM", "PM", "PM"),
    ("ZO", "ZO", "PM", "PB", "PB", "PB", "PB"),
    ("ZO", "ZO", "PM", "PB", "PB", "PB", "PB"),
)

# Tab 3.3  E - EC - Kd rules
DKD_TABLE = (
    ("PS", "NS", "NB", "NB", "NB", "NM", "PS"),
    ("PS", "NS", "NB", "NM", "NM", "NS", "ZO"),
    ("ZO", "NS", "NM", "NM", "NS", "NS", "ZO"),
    ("ZO", "NS", "NS", "NS", "NS", "NS", "ZO"),
    ("ZO", "ZO", "ZO", "ZO", "ZO", "ZO", "ZO"),
    ("PB", "NS", "PS", "PS", "PS", "PS", "PB"),
    ("PB", "PM", "PM", "PM", "PS", "PS", "PB"),
)

TABLES = (DKP_TABLE, DKI_TABLE, DKD_TABLE)


def seven_set_partition():
    low, high = UNIVERSE
    step = (high - low) / 6
    terms = []
    for i, name in enumerate(SET_NAMES):
        peak = low + i * step
        terms.append(Term(name, "trimf", (peak - step, peak, peak + step)))
    return terms


def build_seed_system(mirror_dkp=False):
    """The seed's system. mirror_dkp flips Tab 3.1's sign (NB <-> PB, NM <-> PM,
    NS <-> PS): with e = setpoint - measurement a lagging wheel sits at E = PB,
    where the table as printed lowers Kp (docs/results.md compares both)."""
    low, high = UNIVERSE
    inputs = [Variable(n, low, high, seven_set_partition()) for n in INPUT_NAMES]
    outputs = [Variable(n, low, high, seven_set_partition()) for n in OUTPUT_NAMES]
    rules = []
    for row in range(7):
        for col in range(7):
            consequent = [SET_NAMES.index(table[row][col]) + 1 for table in TABLES]
            if mirror_dkp:
                consequent[0] = len(SET_NAMES) + 1 - consequent[0]
            rules.append(Rule([row + 1, col + 1], consequent))
    return FuzzySystem(BUILTIN_NAME, inputs, outputs, rules)
