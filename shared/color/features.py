"""From raw TCS3200 readings to the features the default classifier uses.

A reading is three frequencies (R, G, B) in Hz, or the periods in µs that the
seed's Tab 4.1 lists (f = 1e6 / period). Calibration maps each channel onto
[0, 1] between a dark reference (sensor covered: dark current plus ambient
leakage) and a white reference (white card at the working distance), as
MD_TCS230 does. Then:

    u = log2(R / G)   v = log2(B / G)        log-chromaticity
    w = log2((R + G + B) / 3)                brightness

A farther card or a dimmer LED scales R, G and B together, so (u, v) cancel
it and only w moves. Logs, not R / (R + G + B): the sensor's noise is
proportional to the signal, and in log space it has the same size for every
colour, so one fuzzy-set width fits them all.
"""
import math
from collections import namedtuple

from shared.color.table41 import TAB41_PERIODS_US

US_PER_S = 1000000
# Below this fraction of the white reference a channel carries no usable
# colour (it is inside the noise of the dark reference), so it is clamped
# rather than let log() run off to -infinity.
MIN_LEVEL = 1.0 / 1024

# dark_hz, white_hz: (r, g, b) frequencies of the two reference readings
References = namedtuple("References", ("dark_hz", "white_hz"))
Features = namedtuple("Features", ("u", "v", "w"))


def period_us_to_hz(period_us):
    if not period_us > 0:
        raise ValueError("a period must be a positive number of µs, got %r" % (period_us,))
    return US_PER_S / period_us


def hz_to_period_us(frequency_hz):
    if not frequency_hz > 0:
        raise ValueError("a frequency must be a positive number of Hz, got %r" % (frequency_hz,))
    return US_PER_S / frequency_hz


def periods_to_hz(periods_us):
    return tuple(period_us_to_hz(p) for p in periods_us)


def tab41_references():
    """Tab 4.1 has no dark reading (taken as 0 Hz: the seed subtracted none) and
    its white card at 2 cm is the white reference, as `alex color calibrate` asks."""
    return References((0.0, 0.0, 0.0), periods_to_hz(TAB41_PERIODS_US["white"][1]))


def normalise(hz_rgb, references):
    """Each channel as a fraction of (white - dark); clamped at MIN_LEVEL."""
    levels = []
    for i in range(3):
        span_hz = references.white_hz[i] - references.dark_hz[i]
        if not span_hz > 0:
            raise ValueError("the white reference must be brighter than the dark one on every channel")
        level = (hz_rgb[i] - references.dark_hz[i]) / span_hz
        levels.append(level if level > MIN_LEVEL else MIN_LEVEL)
    return levels


def features_of(hz_rgb, references):
    return levels_features(normalise(hz_rgb, references))


def levels_features(levels):
    """(u, v, w) of normalised levels (r, g, b)."""
    r, g, b = levels
    return Features(math.log(r / g) / math.log(2), math.log(b / g) / math.log(2),
                    math.log((r + g + b) / 3) / math.log(2))


def reexpress(hz_rgb, from_references, to_references):
    """A reading taken under one calibration as it would read under another:
    how a user's calibrated sensor is compared with the seed's Tab 4.1 lab."""
    out = []
    for i in range(3):
        level = ((hz_rgb[i] - from_references.dark_hz[i])
                 / (from_references.white_hz[i] - from_references.dark_hz[i]))
        value = to_references.dark_hz[i] + level * (to_references.white_hz[i] - to_references.dark_hz[i])
        out.append(value if value > 1.0 else 1.0)
    return tuple(out)
