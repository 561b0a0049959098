"""The seed report's Tab 4.1 and Tab 4.2, as printed (Ch. 4.2).

Tab 4.1 gives, for each colour card, the TCS3200 output period in µs under the
red, green and blue filters at 8 cm ("far") and 2 cm ("near"). A longer period
is less light. We assume the seed measured at 20 % output scaling (S0=H, S1=L),
the usual student wiring: its 1.7-29 kHz fit that range, not 2 % or 100 %.

Tab 4.2 marks each colour LOW, MED or HIGH on each channel. Its inconsistencies
with Tab 4.1 are computed in shared/color/seed.py, not asserted here.
"""

COLORS = ("black", "green", "red", "orange", "blue", "purple", "white")
VICTIMS = ("red", "green")
CHANNELS = ("r", "g", "b")
NEAR_CM = 2
FAR_CM = 8
TABLE_SCALING_PERCENT = 20

# colour: ((R, G, B) far at 8 cm, (R, G, B) near at 2 cm), periods in µs
TAB41_PERIODS_US = {
    "black": ((571, 527, 364), (433, 390, 263)),
    "green": ((355, 296, 258), (199, 125, 138)),
    "red": ((252, 399, 258), (92, 234, 170)),
    "orange": ((197, 302, 253), (80, 166, 151)),
    "blue": ((367, 286, 191), (186, 94, 52)),
    "purple": ((294, 306, 202), (128, 112, 60)),
    "white": ((85, 80, 59), (51, 41, 34)),
}

LOW, MED, HIGH = 0, 1, 2
LEVEL_NAMES = ("LOW", "MED", "HIGH")

# colour: (R level, G level, B level), Tab 4.2 row by row
TAB42_RULES = {
    "black": (LOW, LOW, LOW),
    "green": (MED, MED, MED),
    "red": (LOW, MED, LOW),
    "orange": (LOW, MED, MED),
    "blue": (MED, LOW, LOW),
    "purple": (MED, LOW, MED),
    "white": (MED, MED, MED),
}


def tab41_readings():
    """The 14 readings of Tab 4.1 as (colour, distance_cm, (r_us, g_us, b_us))."""
    readings = []
    for color in COLORS:
        far_us, near_us = TAB41_PERIODS_US[color]
        readings.append((color, FAR_CM, far_us))
        readings.append((color, NEAR_CM, near_us))
    return readings
