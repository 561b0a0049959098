"""The default colour classifier: fuzzy sets over calibrated, brightness-
normalised features (shared/color/features.py), learnt from a calibration
table (Tab 4.1 built in).

A colour's fuzzy set is learnt from its reference readings:
  * its path: where the card's (u, v, w) goes as it moves from the farthest to
    the nearest recorded distance. With recorded distances (Tab 4.1's 2 and
    8 cm, or `alex color learn`'s), each channel is interpolated as reflected
    light falls off, 1/sqrt(level) linear in distance (an inverse-square law
    with an offset, which two readings determine), at even distance steps;
    without distances, straight between the readings in order of brightness;
  * chromaticity: membership is 1 on the path and falls linearly to 0 at
    CHROMA_RADIUS from it;
  * brightness: 1 over the path's brightness widened by the lighting it must
    tolerate (LIGHT_GAIN_LOW..HIGH), falling to 0 over BRIGHTNESS_RAMP beyond.
A colour's degree (its membership) is the best, along the path, of the min
(AND) of the two: "could this reading be that card?".

Distance is measured in the shape of the sensor's noise. Each channel's noise
is proportional to its signal, so in log units it has the same size sigma on
R, G and B; u and v share G's noise, and the distance that treats every
direction alike is sqrt(2/3 (du^2 - du dv + dv^2)): the per-channel log2 error
that would explain the offset.

Fuzzy sets say what is possible, not how often. Where two sets overlap (a dim
purple card at 8 cm looks like a lit black one), the choice is weighted by how
likely the reading is for each colour: its likelihood, averaged over the
path's even distance steps and over the tolerated lighting, with the noise of
NOISE_FRACTION per channel. That weight is learnt from the same table, and
is what the confidence reports (the winner's share of the likelihood of all
colours, equal priors).

The answer is the likeliest colour among those that fit. It is "unknown"
when it does not fit (its degree < MIN_FIRING), when two colours tie, or when
a distractor wins while a victim still has a share of VICTIM_VETO or more:
a rescue robot must not guess, and a missed victim costs more than a second
look.
"""
import math

from shared.color.color_table import builtin_table
from shared.color.features import normalise, tab41_references
from shared.color.result import ColorResult, UNKNOWN
from shared.color.table41 import VICTIMS

from shared.color.features import US_PER_S, levels_features
LN2 = math.log(2)
# 3 % noise per channel is 0.043 in log2 (1 sigma). A reading 0.25 from its
# path (about 6 sigma, as a distance in the noise's own shape) no longer
# belongs; at 0.7 of that (MIN_FIRING) it stops counting as a firing.
CHROMA_RADIUS = 0.25
# Illumination the sets tolerate around the table's own lighting: +-40 %, the
# range the seed's robot meets between a dim maze corner and a lit one.
LIGHT_GAIN_LOW = 0.6
LIGHT_GAIN_HIGH = 1.4
BRIGHTNESS_RAMP = 0.25        # log2 units (stops) from degree 1 to 0 beyond that
STEPS_PER_SEGMENT = 16        # path resolution between two readings without distances
DISTANCE_STEPS = 24           # path resolution over the recorded distances
MIN_FIRING = 0.3
# The noise the likelihood assumes: the 3 % per channel per reading.
NOISE_FRACTION = 0.03
# A distractor is not called while a victim keeps this share of the likelihood.
# Chosen on model samples apart from the benchmark's (seeds 100-109, 70,000
# samples, 3 % noise): at 0.1 % no victim was called another colour; at 0.2 %
# two were, at 0.5 % three. Each step down costs distractors held back as
# "unknown" (mostly orange cards that red could still explain).
VICTIM_VETO = 0.001
TIE_SHARE = 1e-9              # shares this close are a tie: two names for one card

SQRT_2_3 = math.sqrt(2.0 / 3.0)
SQRT_1_2 = math.sqrt(0.5)
LOG2_GAIN_LOW = math.log(LIGHT_GAIN_LOW) / LN2
LOG2_GAIN_HIGH = math.log(LIGHT_GAIN_HIGH) / LN2
SIGMA_LOG2 = NOISE_FRACTION / LN2                # per-channel noise in log2 units
HALF_INV_VAR = 0.5 / (SIGMA_LOG2 * SIGMA_LOG2)
# g, the mean of three channels' logs, has 1/sqrt(3) of one channel's noise
HALF_INV_VAR_W = 1.5 / (SIGMA_LOG2 * SIGMA_LOG2)
# gain uniform in LOW..HIGH: log2(gain) has density ln2 * 2**o / (HIGH - LOW)
LOG_GAIN_DENSITY_0 = math.log(LN2 / (LIGHT_GAIN_HIGH - LIGHT_GAIN_LOW))


def log_brightness_likelihood(offset):
    """log density of g - g_path = log2(gain) + noise, gain uniform over the
    tolerated lighting: the uniform gain's density inside, Gaussian tails of
    w's noise outside."""
    if offset < LOG2_GAIN_LOW:
        return LOG_GAIN_DENSITY_0 + LOG2_GAIN_LOW * LN2 \
            - HALF_INV_VAR_W * (LOG2_GAIN_LOW - offset) ** 2
    if offset > LOG2_GAIN_HIGH:
        return LOG_GAIN_DENSITY_0 + LOG2_GAIN_HIGH * LN2 \
            - HALF_INV_VAR_W * (offset - LOG2_GAIN_HIGH) ** 2
    return LOG_GAIN_DENSITY_0 + offset * LN2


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


def _levels_features(levels):
    """(u, v, w, g): features_of's three, and g = the mean of the log2 levels
    (geometric brightness). Per-channel log noise splits exactly into the
    chromaticity plane and g, independently; w (log of the mean) does not."""
    r, g, b = levels
    u, v, w = levels_features(levels)
    return (u, v, w, (math.log(r) + math.log(g) + math.log(b)) / (3 * LN2))


def path_by_distance(samples, references):
    """(u, v, w) at DISTANCE_STEPS + 1 even distance steps over the recorded
    distances, or None when fewer than two distinct distances are recorded.
    samples: [(distance_cm or None, (r, g, b) Hz)]."""
    by_distance = {}
    for distance_cm, hz in samples:
        if distance_cm is None:
            return None
        by_distance.setdefault(distance_cm, []).append(normalise(hz, references))
    if len(by_distance) < 2:
        return None
    # several readings at one distance: their geometric mean
    knots = []
    for distance_cm in sorted(by_distance):
        group = by_distance[distance_cm]
        if len(group) == 1:
            knots.append((distance_cm, group[0]))
            continue
        knots.append((distance_cm, [math.exp(sum(math.log(l[i]) for l in group) / len(group))
                                    for i in range(3)]))
    near_cm, far_cm = knots[0][0], knots[-1][0]
    points = []
    segment = 0
    for step in range(DISTANCE_STEPS + 1):
        d = near_cm + (far_cm - near_cm) * step / DISTANCE_STEPS
        while segment < len(knots) - 2 and d > knots[segment + 1][0]:
            segment += 1
        (da, la), (db, lb) = knots[segment], knots[segment + 1]
        t = (d - da) / (db - da)
        if t <= 0.0 or t >= 1.0:       # a recorded reading: exactly itself
            levels = la if t <= 0.0 else lb
        else:
            levels = []
            for i in range(3):
                inv_a, inv_b = la[i] ** -0.5, lb[i] ** -0.5    # 1/sqrt(level): linear in distance
                levels.append((inv_a + t * (inv_b - inv_a)) ** -2)
        points.append(_levels_features(levels))
    return points


def path_by_brightness(features):
    """(u, v, w, g) straight between the readings in order of brightness.
    features: _levels_features of each reading."""
    ordered = sorted(features, key=lambda f: f[2])
    points = []
    for i in range(len(ordered)):
        a = ordered[i]
        if i + 1 == len(ordered):
            points.append(a)
            break
        b = ordered[i + 1]
        for k in range(STEPS_PER_SEGMENT):
            t = k / STEPS_PER_SEGMENT
            points.append(tuple(a[j] + t * (b[j] - a[j]) for j in range(4)))
    return points


class ColorSet:
    """One colour's learnt fuzzy set: a path through (chromaticity, brightness)."""

    def __init__(self, name, samples, references):
        self.name = name
        path = path_by_distance(samples, references)
        if path is None:
            path = path_by_brightness([_levels_features(normalise(hz, references))
                                       for _, hz in samples])
        # (p, q, w, g): chromaticity in the noise's own plane, both brightnesses
        self.points = []
        for u, v, w, g in path:
            p, q = noise_plane(u, v)
            self.points.append((p, q, w, g))

    def degree(self, px, py, w, g=None):
        return self.degree_and_likelihood(px, py, w, w if g is None else g)[0]

    def degree_and_likelihood(self, px, py, w, g):
        """(degree, log likelihood). The degree is the max over the path of
        min(chroma degree, brightness degree): a reading must match the
        chromaticity the card has at a brightness it could have under the
        tolerated lighting, not each separately. The likelihood is the mean
        over the path's points of the chance of this reading there."""
        best = 0.0
        exponents = []
        for ax, ay, aw, ag in self.points:
            d2 = (px - ax) ** 2 + (py - ay) ** 2
            offset = w - aw
            exponents.append(log_brightness_likelihood(g - ag) - HALF_INV_VAR * d2)
            chroma = 1.0 - math.sqrt(d2) / CHROMA_RADIUS
            if chroma <= best:
                continue
            if offset < LOG2_GAIN_LOW:
                bright = 1.0 - (LOG2_GAIN_LOW - offset) / BRIGHTNESS_RAMP
            elif offset > LOG2_GAIN_HIGH:
                bright = 1.0 - (offset - LOG2_GAIN_HIGH) / BRIGHTNESS_RAMP
            else:
                bright = 1.0
            degree = chroma if chroma < bright else bright
            if degree > best:
                best = degree
        top = max(exponents)
        total = 0.0
        for e in exponents:
            total += math.exp(e - top)
        return best, top + math.log(total / len(exponents))


class FeatureClassifier:
    name = "default"

    def __init__(self, tables=None, references=None, victims=VICTIMS):
        """tables: ColorTables, later ones overriding a colour of earlier ones
        (the user's learnt colours over Tab 4.1). references: the calibration
        the readings to classify were taken under (Tab 4.1's by default)."""
        tables = tables or [builtin_table()]
        self.victims = victims
        self.references = references or tab41_references()
        sources, order = {}, []
        for table in tables:
            for name in table.colors():
                if name not in sources:
                    order.append(name)
                sources[name] = (table.samples(name), table.references)
        self.colors = tuple(order)
        self.sets = [ColorSet(name, sources[name][0], sources[name][1]) for name in order]

    def memberships_and_shares(self, r_hz, g_hz, b_hz):
        """({colour: degree}, {colour: share of the likelihood}) of one reading;
        the shares sum to 1 (equal priors)."""
        u, v, w, g = _levels_features(normalise((r_hz, g_hz, b_hz), self.references))
        px, py = noise_plane(u, v)
        memberships, log_likelihoods = {}, {}
        for colour_set in self.sets:
            degree, log_likelihood = colour_set.degree_and_likelihood(px, py, w, g)
            memberships[colour_set.name] = degree
            log_likelihoods[colour_set.name] = log_likelihood
        top = max(log_likelihoods.values())
        shares = {}
        for name in log_likelihoods:
            shares[name] = math.exp(log_likelihoods[name] - top)
        total = sum(shares.values())
        for name in shares:
            shares[name] /= total
        return memberships, shares

    def classify_hz(self, r_hz, g_hz, b_hz):
        memberships, shares = self.memberships_and_shares(r_hz, g_hz, b_hz)
        return self.decide(memberships, shares)

    def decide(self, memberships, shares, victim_veto=VICTIM_VETO):
        """The ColorResult for one reading's memberships and likelihood shares."""
        best, best_share, second_share = UNKNOWN, 0.0, 0.0
        for name in self.colors:
            share = shares[name]
            if share > best_share:
                best, best_share, second_share = name, share, best_share
            elif share > second_share:
                second_share = share
        # best stays UNKNOWN when no share is a positive number (a reading so far
        # off every set that all likelihoods underflow): that is no colour.
        if best == UNKNOWN or memberships[best] < MIN_FIRING or \
                best_share - second_share <= TIE_SHARE:
            return ColorResult(UNKNOWN, 0.0, memberships)
        # A distractor wins, but a victim is still plausible: missing a victim
        # costs more than a second look, so say so rather than rule it out.
        if best not in self.victims:
            for victim in self.victims:
                if shares.get(victim, 0.0) >= victim_veto:
                    return ColorResult(UNKNOWN, best_share, memberships)
        return ColorResult(best, best_share, memberships)

    def classify_periods_us(self, r_us, g_us, b_us):
        return self.classify_hz(US_PER_S / r_us, US_PER_S / g_us, US_PER_S / b_us)
