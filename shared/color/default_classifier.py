"""The default colour classifier: fuzzy sets over calibrated, brightness-
normalised features (shared/color/features.py), learnt from a calibration
table (Tab 4.1 built in).

A colour's fuzzy set is learnt from its reference readings:
  * chromaticity: the readings' (u, v) points, joined in order of brightness
    into a path (a card seen nearer moves along it). Membership is 1 on the
    path and falls linearly to 0 at CHROMA_RADIUS from it;
  * brightness: 1 over the learnt range widened by the lighting it must
    tolerate (LIGHT_GAIN_LOW..HIGH), falling to 0 over BRIGHTNESS_RAMP beyond.
A colour's degree is the min (AND) of the two.

Distance is measured in the shape of the sensor's noise. Each channel's noise
is proportional to its signal, so in log units it has the same size sigma on
R, G and B; u and v share G's noise, and the distance that treats every
direction alike is sqrt(2/3 (du^2 - du dv + dv^2)): the per-channel log2 error
that would explain the offset.

The answer is the colour of highest degree, unless nothing fires strongly
(top degree < MIN_FIRING) or the runner-up comes within TIE_MARGIN of it: then
"unknown". A rescue robot must not guess. The confidence is the winner's lead
over the runner-up.
"""
import math

from shared.color.color_table import builtin_table
from shared.color.features import features_of, tab41_references
from shared.color.result import ColorResult, UNKNOWN
from shared.color.table41 import VICTIMS

US_PER_S = 1000000
# 3 % noise per channel is 0.043 in log2 (1 sigma). A reading 0.25 from its
# path (about 6 sigma, as a distance in the noise's own shape) no longer
# belongs; at 0.7 of that (MIN_FIRING) it stops counting as a firing.
CHROMA_RADIUS = 0.25
# Illumination the sets tolerate around the table's own lighting: +-40 %, the
# range the seed's robot meets between a dim maze corner and a lit one.
LIGHT_GAIN_LOW = 0.6
LIGHT_GAIN_HIGH = 1.4
BRIGHTNESS_RAMP = 0.25        # log2 units (stops) from degree 1 to 0 beyond that
STEPS_PER_SEGMENT = 16        # path resolution between two reference readings
MIN_FIRING = 0.3
TIE_MARGIN = 0.0              # two distractors: only an exact tie is unknown
VICTIM_MARGIN = 0.1           # the lead a victim (or a victim's rival) needs
VICTIM_VETO = 0.3             # a victim this plausible is never ruled out

SQRT_2_3 = math.sqrt(2.0 / 3.0)
SQRT_1_2 = math.sqrt(0.5)
LOG2_GAIN_LOW = math.log(LIGHT_GAIN_LOW) / math.log(2)
LOG2_GAIN_HIGH = math.log(LIGHT_GAIN_HIGH) / math.log(2)


def noise_plane(u, v):
    """(u, v) in coordinates where the noise is round (Euclidean = noise-shaped)."""
    return SQRT_2_3 * (u - 0.5 * v), SQRT_1_2 * v


def distance_to_segment(px, py, ax, ay, bx, by):
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = 0.0 if length2 == 0 else ((px - ax) * dx + (py - ay) * dy) / length2
    if t < 0.0:
        t = 0.0
    elif t > 1.0:
        t = 1.0
    ex, ey = px - (ax + t * dx), py - (ay + t * dy)
    return math.sqrt(ex * ex + ey * ey)


class ColorSet:
    """One colour's learnt fuzzy set: a path through (chromaticity, brightness)."""

    def __init__(self, name, features):
        self.name = name
        ordered = sorted(features, key=lambda f: f.w)
        # (p, q, w) points along the path, STEPS_PER_SEGMENT between readings
        self.points = []
        for i in range(len(ordered)):
            pa, qa = noise_plane(ordered[i].u, ordered[i].v)
            if i + 1 == len(ordered):
                self.points.append((pa, qa, ordered[i].w))
                break
            pb, qb = noise_plane(ordered[i + 1].u, ordered[i + 1].v)
            wa, wb = ordered[i].w, ordered[i + 1].w
            for k in range(STEPS_PER_SEGMENT):
                t = k / STEPS_PER_SEGMENT
                self.points.append((pa + t * (pb - pa), qa + t * (qb - qa), wa + t * (wb - wa)))

    def degree(self, px, py, w):
        """max over the path of min(chroma degree, brightness degree): a reading
        must match the chromaticity the card has at a brightness it could have
        under the tolerated lighting, not each separately."""
        best = 0.0
        for ax, ay, aw in self.points:
            chroma = 1.0 - math.sqrt((px - ax) ** 2 + (py - ay) ** 2) / CHROMA_RADIUS
            if chroma <= best:
                continue
            offset = w - aw
            if offset < LOG2_GAIN_LOW:
                bright = 1.0 - (LOG2_GAIN_LOW - offset) / BRIGHTNESS_RAMP
            elif offset > LOG2_GAIN_HIGH:
                bright = 1.0 - (offset - LOG2_GAIN_HIGH) / BRIGHTNESS_RAMP
            else:
                bright = 1.0
            degree = chroma if chroma < bright else bright
            if degree > best:
                best = degree
        return best


class FeatureClassifier:
    name = "default"

    def __init__(self, tables=None, references=None, victims=VICTIMS):
        """tables: ColorTables, later ones overriding a colour of earlier ones
        (the user's learnt colours over Tab 4.1). references: the calibration
        the readings to classify were taken under (Tab 4.1's by default)."""
        tables = tables or [builtin_table()]
        self.victims = victims
        self.references = references or tab41_references()
        features, order = {}, []
        for table in tables:
            for name in table.colors():
                if name not in features:
                    order.append(name)
                features[name] = table.features(name)
        self.colors = tuple(order)
        self.sets = [ColorSet(name, features[name]) for name in order]

    def classify_hz(self, r_hz, g_hz, b_hz):
        f = features_of((r_hz, g_hz, b_hz), self.references)
        px, py = noise_plane(f.u, f.v)
        memberships = {}
        best, runner_up = UNKNOWN, UNKNOWN
        best_degree, second_degree = 0.0, 0.0
        for colour_set in self.sets:
            degree = colour_set.degree(px, py, f.w)
            memberships[colour_set.name] = degree
            if degree > best_degree:
                runner_up, second_degree = best, best_degree
                best, best_degree = colour_set.name, degree
            elif degree > second_degree:
                runner_up, second_degree = colour_set.name, degree
        lead = best_degree - second_degree
        # Calling a victim, or calling a distractor where a victim came close,
        # needs a clear lead; two distractors close together only decide which
        # non-victim it is, and the argmax is good enough there.
        needed = TIE_MARGIN
        if best in self.victims or (runner_up in self.victims and second_degree > 0.0):
            needed = VICTIM_MARGIN
        if best_degree < MIN_FIRING or lead < needed or lead == 0.0:
            return ColorResult(UNKNOWN, lead, memberships)
        # A distractor wins, but a victim is still plausible: missing a victim
        # costs more than a second look, so say so rather than rule it out.
        if best not in self.victims:
            for victim in self.victims:
                if memberships.get(victim, 0.0) >= VICTIM_VETO:
                    return ColorResult(UNKNOWN, lead, memberships)
        return ColorResult(best, lead, memberships)

    def classify_periods_us(self, r_us, g_us, b_us):
        return self.classify_hz(US_PER_S / r_us, US_PER_S / g_us, US_PER_S / b_us)
