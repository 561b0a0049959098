"""The default colour classifier: fuzzy sets over calibrated, brightness-
normalised features (shared/color/features.py), learnt from a calibration
table (Tab 4.1 built in).

A colour's fuzzy set is learnt from its reference readings, as a cloud of
points in (chromaticity, brightness): where the card can be seen.
  * Distance: with recorded distances (Tab 4.1's 2 and 8 cm, or `alex color
    learn`'s 2, 5 and 8), each channel is interpolated between neighbouring
    readings at even distance steps, under every distance law of the family
    (shared/color/laws.py: softened inverse square, inverse square plus a
    constant, a disc source, 1/d, exponential). Nobody knows which law a
    module follows, so the sets hold for all of them; a table recorded at
    three or more distances weighs the laws by how well each predicts its
    inner readings (law_weights), so a robot's own cards pick its own law.
    Without distances, the path runs straight between the readings in order
    of brightness.
  * Stray light: light that reaches the photodiodes without the card's
    colour, up to STRAY_MAX of the white reference on every channel; it
    pulls a dim card towards white's chromaticity, so each point is repeated
    over that range (weighted by how likely it is under the tolerated lighting).
  * Points closer than about one noise sigma are merged (their weights added).
  * chromaticity: membership is 1 on a point and falls linearly to 0 at
    CHROMA_RADIUS from it;
  * brightness: 1 over the point's brightness widened by the lighting it must
    tolerate (LIGHT_GAIN_LOW..HIGH), falling to 0 over BRIGHTNESS_RAMP beyond.
A colour's degree (its membership) is the best, over the cloud, of the min
(AND) of the two: "could this reading be that card?".

Distance is measured in the shape of the sensor's noise. Each channel's noise
is proportional to its signal, so in log units it has the same size sigma on
R, G and B; u and v share G's noise, and the distance that treats every
direction alike is sqrt(2/3 (du^2 - du dv + dv^2)): the per-channel log2 error
that would explain the offset.

Fuzzy sets say what is possible, not how often. Where two sets overlap (a dim
purple card at 8 cm looks like a lit black one), the choice is weighted by how
likely the reading is for each colour: its likelihood, the weighted mean over
the cloud and over the tolerated lighting, with the noise of NOISE_FRACTION
per channel. The lamp's gain and the stray light are uniform and
independent, so a card washed out by a lot of stray light is a card under a
dim lamp (stray_poses): the likelihood knows how bright each point of the
cloud can be. That weight is learnt from the same table, and is what the
confidence reports (the winner's share of the likelihood of all colours,
equal priors).

Several readings of one card at one pose are classified together by their
joint likelihood (classify_readings_hz): with noise Gaussian in log levels it
depends only on their per-channel geometric mean, with the noise's variance
divided by their number. That is what `alex color classify` does with a
line's "readings", and what the colour service does with its readings.

The answer is the Bayes decision under the costs of a rescue robot's two
mistakes (decide): the colour, or "unknown", with the largest share less
VICTIM_COST times the share of the victims it would give away, less
FALSE_VICTIM_COST times the distractors' share if it is a victim. A missed
victim costs more than a second look, and a false one sends the robot to
rescue a distractor. It is also "unknown" when the winner does not fit (its
degree < MIN_FIRING) and when two colours tie.
"""
import math

from shared.color.color_table import builtin_table
from shared.color.features import normalise, tab41_references
from shared.color.laws import LAW_NAMES, interpolate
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
# What each mistake costs against one right answer, for decide()'s Bayes rule:
# a victim called another known colour (the robot leaves it) VICTIM_COST, a
# distractor called a victim (it goes to rescue a cone) FALSE_VICTIM_COST.
# So a distractor is called only when it is 1000 times likelier than every
# victim together, and a victim only when its share beats 4 times the
# distractors'. `bench_color.py --oracle --cost-sweep` measures the trade-off
# over the five laws with stray light on seeds 100 and 200 (apart from the
# benchmark's), each beside the best any rule can do at the same risk.
# 1000: an expected 0.007 % of victims given away on one reading, under the
# model's exact posteriors; 2 of 6,000 were on those seeds, both cards the
# exact Bayes classifier, knowing the law, also puts at 99.9 % orange or more.
# 4 rather than 2: 0.13 points of accuracy on the family, but on a robot
# whose red and orange cards nearly coincide (the benchmark's 5 %-off
# offset-square robot, learnt) 2 calls 1.9 % of distractors victims, 4 0.9 %
# (as the rule this replaced did), 8 0.4 % for 1.5 more points there.
VICTIM_COST = 1000.0
FALSE_VICTIM_COST = 4.0
TIE_SHARE = 1e-9              # shares this close are a tie: two names for one card
# Stray light the sets tolerate: up to 5 % of the white reference's level on
# every channel (light that reaches the photodiodes without the card's
# colour: the LED's glare off the lens, a lit maze), on STRAY_STEPS steps
# (12 give the same posteriors within a KL divergence of 0.001 on the
# benchmark's disc and exponential samples, at 1.4x the points).
STRAY_MAX = 0.05
STRAY_STEPS = 8
# Cloud points closer than this are merged: one noise sigma (log2 units) in
# chromaticity, two of g's (the lighting's spread blurs brightness anyway).
# Half these sizes gave the same answers on the benchmark at 3x the cost
# (measured before the points had a brightest gain). Points whose brightest
# gains differ by CELL_GAIN_TOP (log2 units, 4 sigma of g) are not merged:
# the mass a lamp leaves in reach grows as gain^2 and is not the mean of two
# ceilings (merged anyway, the posteriors were 10x further from the exact ones).
CELL_LOG2 = NOISE_FRACTION / LN2
CELL_LOG2_W = 2.0 * CELL_LOG2 / math.sqrt(3.0)
CELL_GAIN_TOP = 0.1
# Beyond this chromaticity distance from a cloud's box a colour has degree 0
# and a share below 1e-14: it is not evaluated at all.
FAR_CHROMA = 0.4
# A law explaining a table's cards this much worse than the others is dropped.
MIN_LAW_WEIGHT = 1e-4
NO_WEIGHT = -1e6              # log weight of a point that counts for the degree only

SQRT_2_3 = math.sqrt(2.0 / 3.0)
SQRT_1_2 = math.sqrt(0.5)
LOG_HALF = math.log(0.5)
LOG2_GAIN_LOW = math.log(LIGHT_GAIN_LOW) / LN2
LOG2_GAIN_HIGH = math.log(LIGHT_GAIN_HIGH) / LN2
SIGMA_LOG2 = NOISE_FRACTION / LN2                # per-channel noise in log2 units
HALF_INV_VAR = 0.5 / (SIGMA_LOG2 * SIGMA_LOG2)
CHROMA_RADIUS_2 = CHROMA_RADIUS * CHROMA_RADIUS


def noise_plane(u, v):
    """(u, v) in coordinates where the noise is round (Euclidean = noise-shaped)."""
    return SQRT_2_3 * (u - 0.5 * v), SQRT_1_2 * v


def _levels_features(levels):
    """(u, v, w, g): features_of's three, and g = the mean of the log2 levels
    (geometric brightness). Per-channel log noise splits exactly into the
    chromaticity plane and g, independently; w (log of the mean) does not."""
    r, g, b = levels
    u, v, w = levels_features(levels)
    return (u, v, w, (math.log(r) + math.log(g) + math.log(b)) / (3 * LN2))


def knots_by_distance(samples, references):
    """[(distance_cm, levels)] sorted by distance, several readings at one
    distance merged into their geometric mean; None when fewer than two
    distinct distances are recorded. samples: [(distance_cm or None, (r, g, b) Hz)]."""
    by_distance = {}
    for distance_cm, hz in samples:
        if distance_cm is None:
            return None
        by_distance.setdefault(distance_cm, []).append(normalise(hz, references))
    if len(by_distance) < 2:
        return None
    knots = []
    for distance_cm in sorted(by_distance):
        group = by_distance[distance_cm]
        if len(group) == 1:
            knots.append((distance_cm, group[0]))
            continue
        knots.append((distance_cm, [math.exp(sum(math.log(l[i]) for l in group) / len(group))
                                    for i in range(3)]))
    return knots


def levels_by_distance(knots, law, steps=None):
    """The card's normalised (r, g, b) at steps + 1 even distance steps over
    the recorded distances, each channel following `law` between neighbouring
    knots (shared/color/laws.py). steps: DISTANCE_STEPS by default."""
    steps = steps or DISTANCE_STEPS
    near_cm, far_cm = knots[0][0], knots[-1][0]
    out = []
    segment = 0
    for step in range(steps + 1):
        d = near_cm + (far_cm - near_cm) * step / steps
        while segment < len(knots) - 2 and d > knots[segment + 1][0]:
            segment += 1
        (da, la), (db, lb) = knots[segment], knots[segment + 1]
        if d <= da or d >= db:          # a recorded reading: exactly itself
            out.append(list(la if d <= da else lb))
        else:
            out.append([interpolate(law, da, la[i], db, lb[i], d) for i in range(3)])
    return out


def levels_by_brightness(levels):
    """Straight (in log levels) between the readings in order of brightness:
    the path of a card recorded without distances."""
    ordered = sorted(levels, key=lambda l: l[0] + l[1] + l[2])
    out = []
    for i in range(len(ordered)):
        a = ordered[i]
        if i + 1 == len(ordered):
            out.append(list(a))
            break
        b = ordered[i + 1]
        for k in range(STEPS_PER_SEGMENT):
            t = k / STEPS_PER_SEGMENT
            out.append([a[j] * (b[j] / a[j]) ** t for j in range(3)])
    return out


def stray_poses(stray_max=STRAY_MAX, steps=None):
    """[(s, weight, log2 of the highest gain)]: stray light s relative to the
    lit card (stray / gain) on an even grid over 0..stray_max / LIGHT_GAIN_LOW
    (trapezoid weights), with the brightest lamp that allows it: stray is
    uniform in 0..stray_max and gain in the tolerated lighting, so a high s
    needs a dim lamp (gain <= stray_max / s). A card washed out by stray light
    is a dim card: seen brighter, it is not that card. steps: STRAY_STEPS by
    default. Without stray light, [(0, 1, log2 LIGHT_GAIN_HIGH)]."""
    steps = steps or STRAY_STEPS
    if not stray_max > 0:
        return [(0.0, 1.0, LOG2_GAIN_HIGH)]
    top = stray_max / LIGHT_GAIN_LOW
    out = []
    for k in range(steps + 1):
        s = top * k / steps
        high = LIGHT_GAIN_HIGH if s * LIGHT_GAIN_HIGH <= stray_max else stray_max / s
        if high > LIGHT_GAIN_LOW:       # the last step allows no lamp at all
            out.append((s, 0.5 if k in (0, steps) else 1.0, math.log(high) / LN2))
    return out


def log_erfc(x):
    """log(erfc(x)) for x >= 0, without underflow (Numerical Recipes' erfcc,
    fractional error < 1.2e-7): the same on CPython and MicroPython, which
    may have no math.erfc."""
    t = 1.0 / (1.0 + 0.5 * x)
    return math.log(t) - x * x - 1.26551223 + t * (1.00002368 + t * (0.37409196 + t * (
        0.09678418 + t * (-0.18628806 + t * (0.27886807 + t * (-1.13520398 + t * (
            1.48851587 + t * (-0.82215223 + t * 0.17087277))))))))


def log_normal_interval(a, b):
    """log(Phi(b) - Phi(a)) for a < b: the chance that a standard normal
    lands in [a, b], accurate far out in either tail."""
    if b < 0.0:                         # both in the lower tail: the mirror image
        a, b = -b, -a
    if a > 0.0:                         # both in the upper tail: Q(a) - Q(b)
        la = log_erfc(a * SQRT_1_2)
        # Q(b) / Q(a) < exp(-(b^2 - a^2) / 2): beyond e^-30, nothing to take off
        if (b - a) * (b + a) < 60.0:
            difference = 1.0 - math.exp(log_erfc(b * SQRT_1_2) - la)
            la += math.log(difference) if difference > 0.0 else -745.0
        return LOG_HALF + la
    outside = 0.0
    if b < 8.0:
        outside += math.exp(log_erfc(b * SQRT_1_2))
    if a > -8.0:
        outside += math.exp(log_erfc(-a * SQRT_1_2))
    return math.log(1.0 - 0.5 * outside) if outside < 2.0 else -745.0


def law_weights(tables_samples, references, laws=LAW_NAMES):
    """[(law, weight)]: how well each distance law explains a table's cards.
    A sensor follows one law for every card, so readings at three or more
    distances tell the laws apart: each law predicts every inner reading from
    its neighbours, and is weighted by the likelihood of what was read there
    (NOISE_FRACTION per channel). Two distances say nothing: equal weights.
    tables_samples: {colour: [(distance_cm or None, (r, g, b) Hz)]}."""
    log_likelihood = dict((law, 0.0) for law in laws)
    inner = 0
    for name in tables_samples:
        knots = knots_by_distance(tables_samples[name], references)
        if knots is None or len(knots) < 3:
            continue
        for k in range(1, len(knots) - 1):
            (da, la), (dm, lm), (db, lb) = knots[k - 1], knots[k], knots[k + 1]
            inner += 1
            for law in laws:
                for i in range(3):
                    error = math.log(interpolate(law, da, la[i], db, lb[i], dm) / lm[i])
                    log_likelihood[law] -= 0.5 * (error / NOISE_FRACTION) ** 2
    if not inner:
        return [(law, 1.0 / len(laws)) for law in laws]
    top = max(log_likelihood.values())
    weights = [(law, math.exp(log_likelihood[law] - top)) for law in laws]
    total = sum(w for _, w in weights)
    return [(law, w / total) for law, w in weights if w / total >= MIN_LAW_WEIGHT]


class ColorSet:
    """One colour's learnt fuzzy set: a cloud of points in (chromaticity,
    brightness) where the card can be, over every distance law of the family,
    every distance between the recorded ones and the stray light tolerated."""

    def __init__(self, name, samples, references, laws=None, stray_max=STRAY_MAX):
        """laws: [(law, weight)] (law_weights), equal weights over the family by default."""
        self.name = name
        if laws is None:
            laws = [(law, 1.0) for law in LAW_NAMES]
        knots = knots_by_distance(samples, references)
        if knots is None:
            paths = [(levels_by_brightness([normalise(hz, references) for _, hz in samples]), 1.0)]
        else:
            paths = [(levels_by_distance(knots, law), weight) for law, weight in laws]
        strays = stray_poses(stray_max)
        # Without stray light the lamp's gain is uniform: log2(gain) has a
        # density growing as gain; with it, (s, log2 gain) has one growing as
        # gain^2 (s = stray / gain stretches by gain) up to the s's own ceiling.
        self.gain_power = 2 if stray_max > 0 else 1
        self.log_gain_density = math.log(LN2 / ((LIGHT_GAIN_HIGH - LIGHT_GAIN_LOW)
                                                * (stray_max if stray_max > 0 else 1.0)))
        # Points closer than CELL (in noise sigmas) are merged, their weights added:
        # the laws agree near the recorded readings, and this keeps the cloud small.
        cells = {}
        for path, law_weight in paths:
            for levels in path:
                for s, stray_weight, gain_top in strays:
                    weight = law_weight * stray_weight
                    lit = [levels[0] + s, levels[1] + s, levels[2] + s]
                    u, v, w, g = _levels_features(lit)
                    p, q = noise_plane(u, v)
                    key = (int(math.floor(p / CELL_LOG2)), int(math.floor(q / CELL_LOG2)),
                           int(math.floor(g / CELL_LOG2_W)),
                           int(math.floor(gain_top / CELL_GAIN_TOP)))
                    cell = cells.get(key)
                    if cell is None:
                        cells[key] = [p * weight, q * weight, w * weight, g * weight, weight,
                                      gain_top * weight]
                    else:
                        cell[0] += p * weight
                        cell[1] += q * weight
                        cell[2] += w * weight
                        cell[3] += g * weight
                        cell[4] += weight
                        cell[5] += gain_top * weight
        total = sum(c[4] for c in cells.values())
        # (p, q, w, g, log weight, log2 of the highest gain): chromaticity in the
        # noise's own plane, both brightnesses, and how bright a lamp may show it
        self.points = []
        for key in sorted(cells):
            p, q, w, g, weight, gain_top = cells[key]
            self.points.append((p / weight, q / weight, w / weight, g / weight,
                                math.log(weight / total), gain_top / weight))
        # The recorded readings themselves, unmerged, for the degree only (a
        # weight of nothing): a card read as it was recorded is fully itself.
        for _, levels in (knots or []):
            u, v, w, g = _levels_features(levels)
            p, q = noise_plane(u, v)
            self.points.append((p, q, w, g, NO_WEIGHT, LOG2_GAIN_HIGH))
        self.box = (min(pt[0] for pt in self.points) - FAR_CHROMA,
                    max(pt[0] for pt in self.points) + FAR_CHROMA,
                    min(pt[1] for pt in self.points) - FAR_CHROMA,
                    max(pt[1] for pt in self.points) + FAR_CHROMA)

    def degree(self, px, py, w, g=None):
        return self.degree_and_likelihood(px, py, w, w if g is None else g)[0]

    def degree_and_likelihood(self, px, py, w, g, readings=1):
        """(degree, log likelihood) of a reading, or of the mean log levels of
        `readings` readings of one card at one pose (their joint likelihood:
        the noise's variance divided by their number). The degree is the max
        over the cloud of min(chroma degree, brightness degree): a reading must
        match the chromaticity the card has at a brightness it could have
        under the tolerated lighting, not each separately. The likelihood is
        the weighted mean over the cloud of the chance of this reading there.
        None for the likelihood when the reading is far outside the cloud
        (FAR_CHROMA: over 8 sigma away, a share below 1e-14)."""
        box = self.box
        if px < box[0] or px > box[1] or py < box[2] or py > box[3]:
            return 0.0, None
        half_inv_var = HALF_INV_VAR * readings
        # g's noise (a mean of three channels' logs, of `readings` readings)
        sigma_g = SIGMA_LOG2 / math.sqrt(3.0 * readings)
        k = self.gain_power * LN2
        k_sigma2 = k * sigma_g * sigma_g
        # the brightness term's largest value: no point can add more than this
        bright_cap = self.log_gain_density + k * LOG2_GAIN_HIGH + 0.5 * k * k_sigma2
        best = 0.0
        # Two passes: the closed form needs erfc, so first an upper bound of
        # every point's exponent (the normal's tail without its erfc), then the
        # exact value only where the bound comes within 30 of the best (what is left
        # out weighs under e^-26 against it).
        candidates = []
        top_bound = -1e300
        for ax, ay, aw, ag, log_weight, gain_top in self.points:
            d2 = (px - ax) ** 2 + (py - ay) ** 2
            chroma_log = log_weight - half_inv_var * d2
            if chroma_log + bright_cap > top_bound - 30.0:
                # the lamp's gain (uniform, as gain^power in log2 units, over
                # LOW..gain_top) convolved with g's Gaussian noise, in closed form
                offset = g - ag
                centre = offset + k_sigma2
                a = (LOG2_GAIN_LOW - centre) / sigma_g
                b = (gain_top - centre) / sigma_g
                base = chroma_log + self.log_gain_density + k * offset + 0.5 * k * k_sigma2
                if a > 0.0:
                    bound = base - 0.5 * a * a
                elif b < 0.0:
                    bound = base - 0.5 * b * b
                else:
                    bound = base
                if bound > top_bound - 30.0:
                    candidates.append((bound, base, a, b))
                    if bound > top_bound:
                        top_bound = bound
            if d2 >= CHROMA_RADIUS_2:
                continue
            chroma = 1.0 - math.sqrt(d2) / CHROMA_RADIUS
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
        exponents = []
        top = -1e300
        for bound, base, a, b in candidates:
            if bound > top_bound - 30.0:
                exponent = base if a < -8.0 and b > 8.0 else base + log_normal_interval(a, b)
                exponents.append(exponent)
                if exponent > top:
                    top = exponent
        total = 0.0
        for e in exponents:
            if e > top - 40.0:
                total += math.exp(e - top)
        return best, top + math.log(total)


class FeatureClassifier:
    name = "default"

    def __init__(self, tables=None, references=None, victims=VICTIMS, laws=LAW_NAMES,
                 stray_max=STRAY_MAX):
        """tables: ColorTables, later ones overriding a colour of earlier ones
        (the user's learnt colours over Tab 4.1). references: the calibration
        the readings to classify were taken under (Tab 4.1's by default).
        laws, stray_max: the distance laws and the stray light the sets hold for."""
        tables = tables or [builtin_table()]
        self.victims = victims
        self.references = references or tab41_references()
        sources, order = {}, []
        self.law_weights = []
        for table in tables:
            samples = dict((name, table.samples(name)) for name in table.colors())
            weights = law_weights(samples, table.references, laws)
            self.law_weights.append(weights)
            for name in table.colors():
                if name not in sources:
                    order.append(name)
                sources[name] = (samples[name], table.references, weights)
        self.colors = tuple(order)
        self.sets = [ColorSet(name, sources[name][0], sources[name][1], sources[name][2], stray_max)
                     for name in order]

    def fused_features(self, readings_hz):
        """(p, q, w, g) of several readings of one card at one pose: the
        features of their per-channel geometric mean level. With noise
        Gaussian in log levels, that mean is all their joint likelihood
        depends on (the rest is the same for every colour)."""
        if not readings_hz:
            raise ValueError("at least one reading is needed")
        sums = [0.0, 0.0, 0.0]
        for hz in readings_hz:
            levels = normalise(hz, self.references)
            for i in range(3):
                sums[i] += math.log(levels[i])
        n = len(readings_hz)
        u, v, w, g = _levels_features([math.exp(x / n) for x in sums])
        px, py = noise_plane(u, v)
        return px, py, w, g

    def memberships_and_shares_readings(self, readings_hz):
        """({colour: degree}, {colour: share of the joint likelihood}) of
        readings of one card at one pose; the shares sum to 1 (equal priors),
        or are all 0 when the readings are far from every colour."""
        px, py, w, g = self.fused_features(readings_hz)
        memberships, log_likelihoods = {}, {}
        for colour_set in self.sets:
            degree, log_likelihood = colour_set.degree_and_likelihood(px, py, w, g,
                                                                      len(readings_hz))
            memberships[colour_set.name] = degree
            log_likelihoods[colour_set.name] = log_likelihood
        known = [x for x in log_likelihoods.values() if x is not None]
        shares = {}
        if not known:
            for name in log_likelihoods:
                shares[name] = 0.0
            return memberships, shares
        top = max(known)
        for name in log_likelihoods:
            x = log_likelihoods[name]
            shares[name] = 0.0 if x is None else math.exp(x - top)
        total = sum(shares.values())
        for name in shares:
            shares[name] /= total
        return memberships, shares

    def memberships_and_shares(self, r_hz, g_hz, b_hz):
        """The same for one reading."""
        return self.memberships_and_shares_readings([(r_hz, g_hz, b_hz)])

    def classify_readings_hz(self, readings_hz):
        """One ColorResult for several readings (r, g, b) Hz of one card at one
        pose, by their joint likelihood (not by a vote of their answers)."""
        memberships, shares = self.memberships_and_shares_readings(readings_hz)
        return self.decide(memberships, shares)

    def classify_hz(self, r_hz, g_hz, b_hz):
        return self.classify_readings_hz([(r_hz, g_hz, b_hz)])

    def decide(self, memberships, shares, victim_cost=VICTIM_COST,
               false_victim_cost=FALSE_VICTIM_COST):
        """The ColorResult for one reading's memberships and likelihood shares:
        the answer (a colour, or "unknown", worth 0) that maximises its share
        - victim_cost x the share of the victims it is not (if it is a known
        colour, they would be given away) - false_victim_cost x the share of
        the distractors (if it is a victim, one would be sent for). That is
        the Bayes rule for those costs: on true posteriors no rule with the
        same expected victims lost and false victims is more often right."""
        victim_share = 0.0
        for victim in self.victims:
            victim_share += shares.get(victim, 0.0)
        best, best_value, second_value = UNKNOWN, -1e300, -1e300
        for name in self.colors:
            share = shares[name]
            if name in self.victims:
                value = share - victim_cost * (victim_share - share) \
                    - false_victim_cost * (1.0 - victim_share)
            else:
                value = share - victim_cost * victim_share
            if value > best_value:
                best, best_value, second_value = name, value, best_value
            elif value > second_value:
                second_value = value
        # best stays UNKNOWN when no share is a positive number (a reading so far
        # off every set that all likelihoods underflow): that is no colour.
        if best == UNKNOWN or shares[best] <= 0.0 or memberships[best] < MIN_FIRING or \
                best_value - second_value <= TIE_SHARE:
            return ColorResult(UNKNOWN, 0.0, memberships)
        # A victim is still plausible behind a distractor, or a distractor behind
        # a victim: a second look costs less than either mistake.
        if best_value <= 0.0:
            return ColorResult(UNKNOWN, shares[best], memberships)
        return ColorResult(best, shares[best], memberships)

    def classify_periods_us(self, r_us, g_us, b_us):
        return self.classify_hz(US_PER_S / r_us, US_PER_S / g_us, US_PER_S / b_us)
