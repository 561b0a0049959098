#!/usr/bin/env python3
"""Colour-recognition benchmark: accuracy of the seed's
classifiers and the default one, on Tab 4.1 and on every distance law of the
sensor model, each beside its Bayes limit; the built-in table against one
learnt from each law's own cards; fusion of several readings; and the
TCS3200 driver's reading time in the sim. Prints the Markdown tables of
docs/results.md and docs/benchmarks.md.

    python tools/bench/bench_color.py [--per-color 500] [--seed 1] [--oracle] [--cost-sweep]
                                      [--held-out 1000,2000,3000]

Samples: per sample one card at one pose: distance uniform in 2-8 cm,
illumination gain uniform in 0.6-1.4, stray light uniform in 0-5 % of the
white card's 2 cm level; then each reading with relative noise per channel,
Gaussian with sigma 3 % (the issue's "3 % noise"). Drawn with
shared.color.rng, so the run is reproducible.
"""
import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))

from device.hal.sim import SimHal  # noqa: E402
from device.hal.sim_tcs3200 import SimScene, SimTCS3200  # noqa: E402
from device.tcs3200 import TCS3200  # noqa: E402
from shared.color import COLORS, UNKNOWN, VICTIMS, make_classifier  # noqa: E402
from shared.color.rng import Rng  # noqa: E402
from shared.color.color_table import ColorTable  # noqa: E402
from shared.color.default_classifier import FeatureClassifier, STRAY_MAX  # noqa: E402
from shared.color.features import References  # noqa: E402
from shared.color.laws import DEFAULT_LAW, LAW_NAMES  # noqa: E402
from shared.color.seed import tab42_inconsistencies  # noqa: E402
from shared.color.sensor_model import SensorModel  # noqa: E402
from shared.color.table41 import TAB41_PERIODS_US, tab41_readings  # noqa: E402
from device.tcs3200 import median  # noqa: E402

CLASSIFIERS = ("seed", "seed-rules", "default")
PINS = {"s0": 17, "s1": 27, "s2": 22, "s3": 23, "out": 24}
NOISE = 0.03
LEARN_DISTANCES_CM = (2.0, 5.0, 8.0)
LEARN_SAMPLES = 20
ROBOT_SPREAD = 0.05


def model_samples(per_color, seed, noise, gain_range=(0.6, 1.4), distance_range=(2.0, 8.0),
                  uniform_noise=False, law=DEFAULT_LAW, stray_max=STRAY_MAX):
    """[(colour, (r, g, b, clear) Hz)]: one reading per sample."""
    return [(color, readings[0]) for color, readings in family_samples(
        per_color, seed, noise, law, 1, stray_max, gain_range, distance_range, uniform_noise)]


def family_samples(per_color, seed, noise=NOISE, law=DEFAULT_LAW, readings=1, stray_max=STRAY_MAX,
                   gain_range=(0.6, 1.4), distance_range=(2.0, 8.0), uniform_noise=False,
                   periods_table_us=None):
    """[(colour, [readings])]: per sample one card at one pose (distance,
    gain and stray light drawn once), and `readings` readings of it, each
    with its own noise."""
    model, rng, samples = SensorModel(periods_table_us, law=law), Rng(seed), []
    for _ in range(per_color):
        for color in COLORS:
            distance_cm = rng.uniform(*distance_range)
            gain = rng.uniform(*gain_range)
            stray = rng.uniform(0.0, stray_max) if stray_max else 0.0
            samples.append((color, [model.channels_hz(color, distance_cm, gain, noise=noise, rng=rng,
                                                      uniform_noise=uniform_noise, stray=stray)
                                    for _ in range(readings)]))
    return samples


def robot_periods(seed, spread=ROBOT_SPREAD):
    """A Tab 4.1 for another robot: its sensor, LEDs and cards are not the
    seed's, so each card's reading on each channel differs from Tab 4.1 by
    a factor (log-normal, sigma `spread`), the same at both distances.
    spread 0: Tab 4.1 itself."""
    if not spread:
        return TAB41_PERIODS_US
    rng, table = Rng(seed), {}
    for color in COLORS:
        far_us, near_us = TAB41_PERIODS_US[color]
        factors = [math.exp(rng.gauss(0.0, spread)) for _ in range(3)]
        table[color] = (tuple(far_us[i] * factors[i] for i in range(3)),
                        tuple(near_us[i] * factors[i] for i in range(3)))
    return table


def learnt_table(law, seed, distances_cm=LEARN_DISTANCES_CM, samples=LEARN_SAMPLES, noise=NOISE,
                 periods_table_us=None):
    """What `alex color calibrate` then `alex color learn NAME --distances
    2,5,8` record on a robot whose sensor follows `law`: the white card at
    2 cm and every colour at each distance, each the median of `samples`
    noisy readings (the CLI's default --samples), at the lighting and stray
    light of the session (gain 1, no stray: the lab the table was learnt in)."""
    model, rng = SensorModel(periods_table_us, law=law), Rng(seed)

    def measured(color, distance_cm):
        readings = [model.channels_hz(color, distance_cm, noise=noise, rng=rng) for _ in range(samples)]
        return [median([r[i] for r in readings]) for i in range(3)]
    references = References((0.0, 0.0, 0.0), tuple(measured("white", 2.0)))
    table = ColorTable(references)
    for color in COLORS:
        for distance_cm in distances_cm:
            table.add(color, measured(color, distance_cm), distance_cm)
    return table


def evaluate(classifier, samples):
    """samples: [(colour, hz)] or [(colour, [readings])] (fused by the classifier)."""
    pairs = []
    for color, hz in samples:
        if isinstance(hz, list):
            got = classifier.classify_readings_hz([r[:3] for r in hz]).color
        else:
            got = classifier.classify_hz(hz[0], hz[1], hz[2]).color
        pairs.append((color, got))
    return score(pairs)


def score(pairs):
    """The benchmark's measures of [(true colour, answer)]."""
    confusion = {}
    for color, got in pairs:
        confusion[(color, got)] = confusion.get((color, got), 0) + 1
    n = len(pairs)
    correct = sum(v for (a, b), v in confusion.items() if a == b)
    unknown = sum(v for (a, b), v in confusion.items() if b == UNKNOWN)
    victims_unknown = sum(v for (a, b), v in confusion.items() if a in VICTIMS and b == UNKNOWN)
    victim_as_known = sum(v for (a, b), v in confusion.items()
                          if a in VICTIMS and b not in (a, UNKNOWN))
    distractors = sum(1 for c, _ in pairs if c not in VICTIMS)
    false_victims = sum(v for (a, b), v in confusion.items() if a not in VICTIMS and b in VICTIMS)
    per_color = {}
    for color in COLORS:
        total = sum(v for (a, b), v in confusion.items() if a == color)
        per_color[color] = confusion.get((color, color), 0) / total if total else 0.0
    return {"n": n, "answers": [b for _, b in pairs],
            "accuracy": correct / n, "unknown": unknown, "victims_unknown": victims_unknown,
            "victim_as_known": victim_as_known, "false_victims": false_victims,
            "false_victim_rate": false_victims / distractors, "per_color": per_color,
            "confusion": confusion}


def pct(x, digits=2):
    return ("%." + str(digits) + "f %%") % (100 * x)


def table41_section(out):
    classifiers = [make_classifier(n) for n in CLASSIFIERS]
    out.append("| Tab 4.1 reading | R, G, B (µs) | seed (triangles) | seed-rules (Tab 4.2) | default |")
    out.append("|---|---|---|---|---|")
    totals = [0, 0, 0]
    for color, distance_cm, periods in tab41_readings():
        cells = []
        for i, classifier in enumerate(classifiers):
            result = classifier.classify_periods_us(*periods)
            ok = result.color == color
            totals[i] += ok
            cells.append(("%s %.2f" % (result.color, result.confidence)) if ok
                         else "**%s** %.2f ✗" % (result.color, result.confidence))
        out.append("| %s at %d cm | %d, %d, %d | %s |" % (color, distance_cm, periods[0], periods[1],
                                                       periods[2], " | ".join(cells)))
    out.append("| **correct** | | **%d / 14** | **%d / 14** | **%d / 14** |" % tuple(totals))
    return totals


def model_section(out, per_color, seed, noise):
    samples = model_samples(per_color, seed, noise)
    results = {name: evaluate(make_classifier(name), samples) for name in CLASSIFIERS}
    out.append("| on the sensor model (%d samples, noise %s) | seed | seed-rules | default |"
               % (len(samples), pct(noise, 0)))
    out.append("|---|---|---|---|")
    rows = (("accuracy, all 7 colours", lambda r: pct(r["accuracy"])),
            ("victims (red/green) called another known colour", lambda r: str(r["victim_as_known"])),
            ("victims called unknown", lambda r: str(r["victims_unknown"])),
            ("all samples called unknown", lambda r: str(r["unknown"])),
            ("false victims (distractor called red/green)",
             lambda r: "%d (%s)" % (r["false_victims"], pct(r["false_victim_rate"]))))
    for label, cell in rows:
        out.append("| %s | %s |" % (label, " | ".join(cell(results[n]) for n in CLASSIFIERS)))
    for color in COLORS:
        out.append("| %s correct | %s |" % (color, " | ".join(pct(results[n]["per_color"][color], 1)
                                                            for n in CLASSIFIERS)))
    return samples, results


def confusion_section(out, result, title):
    columns = list(COLORS) + [UNKNOWN]
    out.append("%s (rows: true colour, columns: answer)" % title)
    out.append("")
    out.append("| | " + " | ".join(columns) + " |")
    out.append("|---" * (len(columns) + 1) + "|")
    for color in COLORS:
        out.append("| %s | %s |" % (color, " | ".join(str(result["confusion"].get((color, c), 0) or "")
                                                      for c in columns)))


def oracle_log_likelihoods(law, samples, noise=NOISE, stray_max=STRAY_MAX, grid=(31, 17, 21),
                           periods_table_us=None):
    """log p(readings | colour) of every sample under `law`, up to a constant
    that is the same for every colour and every law: the joint likelihood of
    a sample's readings integrated over a grid of poses (distance x gain x
    stray light, each uniform as the samples draw them), with the noise
    Gaussian in log levels. A numpy array, one row per sample, one column
    per colour of COLORS. Needs numpy. The grid is converged: on the 2,100
    single readings of the benchmark's square-stray row, 61 x 33 x 21 poses
    give the same Bayes limit within 0.06 points and the same constrained
    bound within 0.01. The stray light needs its 21 steps: with 7, a dark
    card's posteriors are off (a dim purple card's 0.83 came out 0.91).)"""
    import numpy as np
    model = SensorModel(periods_table_us, law=law)
    distances = np.linspace(2.0, 8.0, grid[0])
    gains = np.linspace(0.6, 1.4, grid[1])
    strays = np.linspace(0.0, stray_max, grid[2]) if stray_max else np.zeros(1)
    white = np.array(model.white_hz)
    means = []
    for color in COLORS:
        base = np.array([model.reflected_hz(color, d) for d in distances])
        hz = base[:, None, None, :] * gains[None, :, None, None] + strays[None, None, :, None] * white
        means.append(np.log(hz).reshape(-1, 3))
    means = np.array(means)                                   # (colour, pose, channel)
    poses = means.shape[1]
    flat = means.reshape(-1, 3)
    mean_norm2 = (flat ** 2).sum(-1)
    readings = len(samples[0][1])
    x = np.array([np.log(np.array([r[:3] for r in rs])).mean(0) for _, rs in samples])
    scale = 0.5 * readings / noise ** 2                       # the mean of n readings: sigma^2 / n
    out = []
    for start in range(0, len(x), 50):
        chunk = x[start:start + 50]
        # |x|^2 is the same for every colour and law: left out
        d2 = -2 * chunk @ flat.T + mean_norm2[None]
        exponent = (-scale * d2).reshape(len(chunk), len(COLORS), poses)
        top = exponent.max(-1, keepdims=True)
        out.append(top[..., 0] + np.log(np.exp(exponent - top).mean(-1)))
    return np.concatenate(out)


def posteriors_of(log_likelihoods):
    """Equal priors: each row's likelihoods as shares that sum to 1."""
    import numpy as np
    shares = np.exp(log_likelihoods - log_likelihoods.max(1, keepdims=True))
    return shares / shares.sum(1, keepdims=True)


def oracle_posteriors(law, samples, noise=NOISE, stray_max=STRAY_MAX, grid=(31, 17, 21),
                      periods_table_us=None):
    """The exact posteriors P(colour | readings) of every sample, equal priors:
    what a classifier that knows the model (its law, the priors of distance,
    gain and stray light, the noise) believes. One row per sample, one
    column per colour of COLORS."""
    return posteriors_of(oracle_log_likelihoods(law, samples, noise, stray_max, grid,
                                                periods_table_us))


def family_posteriors(samples, laws=LAW_NAMES, noise=NOISE, stray_max=STRAY_MAX,
                      grid=(31, 17, 21), periods_table_us=None):
    """The posteriors of a classifier that knows the model but not which law
    of the family the sensor follows (equal priors over the laws): the best
    that the built-in table, which must hold for all of them, can believe."""
    import numpy as np
    per_law = np.array([oracle_log_likelihoods(law, samples, noise, stray_max, grid,
                                               periods_table_us) for law in laws])
    top = per_law.max(0)
    return posteriors_of(top + np.log(np.exp(per_law - top[None]).mean(0)))


def oracle(law, samples, noise=NOISE, stray_max=STRAY_MAX, grid=(31, 17, 21),
           periods_table_us=None, posteriors=None):
    """The score of the plain Bayes classifier on the exact posteriors
    (oracle_posteriors): the argmax, never "unknown", and no victim
    constraint. Its accuracy is the most any classifier can reach on these
    samples; the limit under the victims' own row is constrained_curve's."""
    if posteriors is None:
        posteriors = oracle_posteriors(law, samples, noise, stray_max, grid, periods_table_us)
    return score([(samples[i][0], COLORS[k]) for i, k in enumerate(posteriors.argmax(1))])


LABELS = COLORS + (UNKNOWN,)


def label_risks(posteriors):
    """Per sample and per answer (COLORS, then UNKNOWN), under the exact
    posteriors: (P(the answer is right), P(a victim is called another known
    colour), P(a distractor is called a victim)). "unknown" is never right
    and risks nothing."""
    import numpy as np
    n, k = posteriors.shape
    is_victim = np.array([c in VICTIMS for c in COLORS])
    victim_mass = posteriors[:, is_victim].sum(1, keepdims=True)
    right = np.zeros((n, k + 1))
    right[:, :k] = posteriors
    lost = np.zeros((n, k + 1))
    # a known answer gives away every victim it is not
    lost[:, :k] = victim_mass - posteriors * is_victim[None, :]
    false = np.zeros((n, k + 1))
    false[:, :k] = (1.0 - victim_mass) * is_victim[None, :]
    return right, lost, false


def constrained_answers(risks, lambda_v, lambda_f=0.0):
    """The answer (an index into LABELS) per sample that maximises
    P(right) - lambda_v P(victim lost) - lambda_f P(false victim): the
    Lagrangian (Neyman-Pearson) rule. On exact posteriors no rule with the
    same expected victim and false-victim losses has a higher expected
    accuracy. Ties go to the first label (a colour before "unknown")."""
    right, lost, false = risks
    return (right - lambda_v * lost - lambda_f * false).argmax(1)


def expected_measures(risks, answers, n_victims, n_distractors):
    """(expected accuracy, expected victims -> known per victim, expected false
    victims per distractor) of answers (indices into LABELS), under the exact
    posteriors: the figures a rule reaches on average over the noise, given
    the samples' poses, without the luck of one draw."""
    import numpy as np
    right, lost, false = risks
    rows = np.arange(len(answers))
    return (right[rows, answers].sum() / len(answers), lost[rows, answers].sum() / n_victims,
            false[rows, answers].sum() / n_distractors)


LAMBDAS = (0.0,) + tuple(10 ** (k / 16.0) for k in range(-32, 113))   # 0, then 0.01 .. 1e7
FALSE_VICTIM_TARGET = 0.005


def constrained_curve(risks, n_victims, n_distractors, lambdas=LAMBDAS,
                      false_target=FALSE_VICTIM_TARGET):
    """[(lambda_v, lambda_f, accuracy, victim loss, false victims)] (expected
    values: per sample, per victim, per distractor) of the Lagrangian rule
    at each lambda_v, with the smallest lambda_f of `lambdas` that keeps
    expected false victims within false_target: accuracy against victim
    risk, at its best."""
    curve = []
    for lambda_v in lambdas:
        for lambda_f in lambdas:
            answers = constrained_answers(risks, lambda_v, lambda_f)
            a, l, f = expected_measures(risks, answers, n_victims, n_distractors)
            if f <= false_target:
                curve.append((lambda_v, lambda_f, a, l, f))
                break
    return curve


def constrained_limit(curve, victim_rate, n_victims, n_distractors,
                      false_target=FALSE_VICTIM_TARGET):
    """(reached, bound) at an expected victim loss of at most victim_rate (per
    victim) and false victims of at most false_target (per distractor).
    reached: the accuracy of the curve's rules at that risk, between its two
    neighbouring points (a rule that answers by one or the other at random, in
    proportion, reaches that line). bound: what no rule within the limits can
    exceed. The rule at (lambda_v, lambda_f) maximises the sum over samples of
    P(right) - lambda_v P(lost) - lambda_f P(false), so any rule R within them
    has N A_R <= N A + lambda_v n_victims (victim_rate - L)
    + lambda_f n_distractors (false_target - F); the bound is the least of
    these over the curve."""
    n = float(n_victims + n_distractors)
    points = sorted((l, a) for _, _, a, l, _ in curve)
    reached = 0.0
    for (l0, a0), (l1, a1) in zip(points, points[1:]):
        if l0 <= victim_rate:
            reached = max(reached, a0)
            if victim_rate < l1:
                reached = max(reached, a0 + (a1 - a0) * (victim_rate - l0) / (l1 - l0))
    if points and points[-1][0] <= victim_rate:
        reached = max(reached, points[-1][1])
    bound = min(a + (lambda_v * n_victims * (victim_rate - l)
                     + lambda_f * n_distractors * (false_target - f)) / n
                for lambda_v, lambda_f, a, l, f in curve)
    return reached, bound


def victim_counts(samples):
    n_victims = sum(1 for color, _ in samples if color in VICTIMS)
    return n_victims, len(samples) - n_victims


def beside_limit(result, posteriors, samples, law_posteriors=None):
    """A classifier's score on samples, beside the limits at its own victim
    risk: {"expected": (accuracy, victims lost per victim, false victims per
    distractor) of its answers under the exact posteriors, "limit": (reached,
    bound) of the constrained optimum at that risk, "limit_same_false": what
    it reaches with no more false victims than the classifier's own either,
    "limit_unknown_law": the
    same for a rule on law_posteriors (family_posteriors: the law not known),
    judged under the exact ones, "bayes": the plain Bayes limit's expected
    (accuracy, victims lost), "curve": the constrained curve}."""
    n_victims, n_distractors = victim_counts(samples)
    risks = label_risks(posteriors)
    answers = [LABELS.index(a) for a in result["answers"]]
    import numpy as np
    ours = expected_measures(risks, np.array(answers), n_victims, n_distractors)
    curve = constrained_curve(risks, n_victims, n_distractors)
    # the same with no more false victims than this classifier's own
    curve_same = constrained_curve(risks, n_victims, n_distractors, false_target=ours[2])
    out = {"expected": ours, "curve": curve,
           "limit": constrained_limit(curve, ours[1], n_victims, n_distractors),
           "limit_same_false": constrained_limit(curve_same, ours[1], n_victims, n_distractors,
                                                 false_target=ours[2])[0],
           "bayes": expected_measures(risks, constrained_answers(risks, 0.0), n_victims,
                                      n_distractors)[:2]}
    if law_posteriors is not None:
        # the Lagrangian rule on the law-blind posteriors, scored on the exact ones
        blind = label_risks(law_posteriors)
        points = []
        for lambda_v in LAMBDAS:
            for lambda_f in LAMBDAS:
                a, l, f = expected_measures(risks, constrained_answers(blind, lambda_v, lambda_f),
                                            n_victims, n_distractors)
                if f <= FALSE_VICTIM_TARGET:
                    points.append((lambda_v, lambda_f, a, l, f))
                    break
        # what such rules reach (their bound would not be one: they are not optimal)
        out["limit_unknown_law"] = constrained_limit(points, ours[1], n_victims, n_distractors)[0]
    return out


def zero_of_n_rates(n):
    """(rate with a 50 % chance, rate with a 5 % chance) of losing no victim
    of n: what "0 of n" says about a rule's true rate."""
    return 1.0 - 0.5 ** (1.0 / n), 1.0 - 0.05 ** (1.0 / n)


def target_marks(result, accuracy_target):
    """Whether one row meets the issue's targets: accuracy, victims called
    another known colour, false victims."""
    ok = (result["accuracy"] >= accuracy_target and result["victim_as_known"] == 0
          and result["false_victim_rate"] <= 0.005)
    return "yes" if ok else "no"


def family_section(out, per_color, seed, with_oracle):
    """Every law of the family with the built-in table (Tab 4.1), single
    readings and 2 fused, beside the law's Bayes limit; with the oracle, a
    second table: each row beside the constrained optimum at its own victim
    risk (the law known, and not known)."""
    builtin = make_classifier("default")
    out.append("| law | readings | accuracy | victims → known | victims → unknown | false victims "
               "| Bayes limit (its victims → known) | meets targets |")
    out.append("|---|---|---|---|---|---|---|---|")
    rows = []
    for index, law in enumerate(LAW_NAMES):
        for readings, target in ((1, 0.98), (2, 0.993)):
            samples = family_samples(per_color, seed + 10 * index + readings, law=law, readings=readings)
            r = evaluate(builtin, samples)
            limit = o = None
            if with_oracle:
                posteriors = oracle_posteriors(law, samples)
                o = oracle(law, samples, posteriors=posteriors)
                limit = beside_limit(r, posteriors, samples, family_posteriors(samples))
            rows.append((law, readings, r, limit, victim_counts(samples)[0]))
            out.append("| %s | %d | %s | %d | %d | %s | %s | %s |" % (
                law, readings, pct(r["accuracy"]), r["victim_as_known"], r["victims_unknown"],
                pct(r["false_victim_rate"]),
                "%s (%d)" % (pct(o["accuracy"]), o["victim_as_known"]) if o else "-",
                target_marks(r, target)))
    if not with_oracle:
        return rows
    out += ["", "Each row beside the constrained optimum at its own victim risk: the Bayes rule "
            "on the exact posteriors that maximises expected accuracy with at most that expected "
            "rate of victims called another known colour and at most 0.5 % false victims "
            "(reached by a rule / Lagrangian bound), the law known and not known, and with no "
            "more false victims than the row's own; expected figures, under the exact "
            "posteriors, over these samples' noise.", ""]
    out.append("| law | readings | accuracy (expected) | victims lost, expected per victim "
               "| false victims, expected | limit at that risk (reached / bound) "
               "| law not known | gap | at its false victims too | limit at 0.023 % "
               "| limit at 0.1 % | plain Bayes (its expected victims lost) |")
    out.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    total_victims = {}
    for law, readings, r, limit, n_victims in rows:
        total_victims[readings] = total_victims.get(readings, 0) + n_victims
    for law, readings, r, limit, n_victims in rows:
        n_distractors = r["n"] - n_victims
        a, l, f = limit["expected"]
        half, bound95 = zero_of_n_rates(total_victims[readings])
        at_half = constrained_limit(limit["curve"], half, n_victims, n_distractors)
        at_95 = constrained_limit(limit["curve"], bound95, n_victims, n_distractors)
        out.append("| %s | %d | %s (%s) | %s | %s | %s / %s | %s | %+.2f | %s | %s | %s | %s (%s) |" % (
            law, readings, pct(r["accuracy"]), pct(a), pct(l, 4), pct(f), pct(limit["limit"][0]),
            pct(limit["limit"][1]), pct(limit["limit_unknown_law"]),
            100 * (a - limit["limit"][0]), pct(limit["limit_same_false"]), pct(at_half[0]),
            pct(at_95[0]), pct(limit["bayes"][0]), pct(limit["bayes"][1], 3)))
    for readings in sorted(total_victims):
        half, bound95 = zero_of_n_rates(total_victims[readings])
        out.append("")
        out.append("%d reading(s): no victim lost of %d says the true rate is below %s with 95 %% "
                   "confidence; a rule at %s shows 0 of %d half the time." % (
                       readings, total_victims[readings], pct(bound95, 3), pct(half, 3),
                       total_victims[readings]))
    return rows


def learnt_section(out, per_color, seed, with_oracle, spread):
    """The built-in table against one learnt from the robot's own cards
    (`alex color learn NAME --distances 2,5,8` for every colour), on each
    law; the robot's cards are Tab 4.1's (spread 0) or differ from them."""
    out.append("| law | readings | built-in table | learnt | Bayes limit "
               "| limit at the learnt table's victim risk "
               "| victims → known (built-in, learnt) | false victims (built-in, learnt) "
               "| learnt law weights |")
    out.append("|---|---|---|---|---|---|---|---|---|")
    for index, law in enumerate(LAW_NAMES):
        robot = robot_periods(seed + 10 * index + 7, spread)
        table = learnt_table(law, seed + 10 * index + 5, periods_table_us=robot)
        # the robot's own calibration: the built-in table is compared under it too
        builtin = FeatureClassifier(None, table.references)
        learnt = FeatureClassifier([table], table.references)
        weights = ", ".join("%s %.2f" % lw for lw in learnt.law_weights[0])
        for readings in (1, 2):
            samples = family_samples(per_color, seed + 10 * index + 5 + readings, law=law,
                                     readings=readings, periods_table_us=robot)
            b, l = evaluate(builtin, samples), evaluate(learnt, samples)
            o = limit = None
            if with_oracle:
                posteriors = oracle_posteriors(law, samples, periods_table_us=robot)
                o = oracle(law, samples, posteriors=posteriors)
                limit = beside_limit(l, posteriors, samples)["limit"][0]
            out.append("| %s | %d | %s | %s | %s | %s | %d, %d | %s, %s | %s |" % (
                law, readings, pct(b["accuracy"]), pct(l["accuracy"]),
                pct(o["accuracy"]) if o else "-", pct(limit) if o else "-",
                b["victim_as_known"], l["victim_as_known"],
                pct(b["false_victim_rate"]), pct(l["false_victim_rate"]), weights))


def fusion_section(out, per_color, seed, with_oracle):
    """Joint likelihood against the old service's arithmetic mean of Hz, on
    the default law: the same readings, 1 to 3 per result."""
    classifier = make_classifier("default")
    out.append("| readings per result | fused (joint likelihood) | Bayes limit | limit at its victim risk "
               "| victims → known | false victims | mean of Hz, classified as one reading "
               "| victims → known |")
    out.append("|---|---|---|---|---|---|---|---|")
    for readings in (1, 2, 3):
        samples = family_samples(per_color, seed + readings, readings=readings)
        fused = evaluate(classifier, samples)
        mean = evaluate(classifier, [(c, tuple(sum(r[i] for r in rs) / readings for i in range(4)))
                                     for c, rs in samples])
        o = limit = None
        if with_oracle:
            posteriors = oracle_posteriors(DEFAULT_LAW, samples)
            o = oracle(DEFAULT_LAW, samples, posteriors=posteriors)
            limit = beside_limit(fused, posteriors, samples)["limit"][0]
        out.append("| %d | %s | %s | %s | %d | %s | %s | %d |" % (
            readings, pct(fused["accuracy"]), pct(o["accuracy"]) if o else "-",
            pct(limit) if o else "-", fused["victim_as_known"],
            pct(fused["false_victim_rate"]), pct(mean["accuracy"]), mean["victim_as_known"]))


def noise_section(out, per_color, seed, with_oracle):
    """The default classifier at other noise levels than the 3 % it assumes."""
    classifier = make_classifier("default")
    out.append("| noise per channel | accuracy | Bayes limit | victims → known | victims → unknown "
               "| false victims |")
    out.append("|---|---|---|---|---|---|")
    for noise, uniform in ((0.01, False), (0.02, False), (0.03, False), (0.05, False), (0.03, True)):
        samples = family_samples(per_color, seed, noise, uniform_noise=uniform)
        r = evaluate(classifier, samples)
        # the oracle knows Gaussian noise: for uniform noise it is no limit
        o = oracle(DEFAULT_LAW, samples, noise=noise) if with_oracle and not uniform else None
        label = "uniform +-%s" % pct(noise, 0) if uniform else "Gaussian %s" % pct(noise, 0)
        out.append("| %s | %s | %s | %d | %d | %s |" % (
            label, pct(r["accuracy"]), pct(o["accuracy"]) if o else "-", r["victim_as_known"],
            r["victims_unknown"], pct(r["false_victim_rate"])))


COSTS = ((300.0, 4.0), (500.0, 4.0), (1000.0, 1.0), (1000.0, 2.0), (1000.0, 4.0), (1000.0, 8.0),
         (2000.0, 4.0), (5000.0, 4.0))


def cost_sweep(out, with_oracle, costs=COSTS, seeds=(100, 200), per_color=300):
    """How the default classifier's VICTIM_COST and FALSE_VICTIM_COST trade
    accuracy for victims kept, over the whole family, on samples apart from
    the other tables' (seeds 100 and 200: the ones they were chosen on); with
    the oracle, also each rule's expected victims lost and false victims
    under the exact posteriors, and the constrained optimum at that risk."""
    classifier = make_classifier("default")
    out.append("| VICTIM_COST | FALSE_VICTIM_COST | readings | accuracy | victims → known "
               "| victims → unknown | false victims | expected: accuracy, victims lost, false victims "
               "| limit at that risk |")
    out.append("|---|---|---|---|---|---|---|---|---|")
    for readings in (1, 2):
        rows = []
        for seed in seeds:
            for index, law in enumerate(LAW_NAMES):
                samples = family_samples(per_color, seed + 10 * index + readings, law=law,
                                         readings=readings)
                decided = [classifier.memberships_and_shares_readings([r[:3] for r in rs])
                           for _, rs in samples]
                posteriors = oracle_posteriors(law, samples) if with_oracle else None
                rows.append((samples, decided, posteriors))
        for victim_cost, false_cost in costs:
            pairs, expected, limits, weights = [], [0.0, 0.0, 0.0], 0.0, [0, 0, 0]
            for samples, decided, posteriors in rows:
                answers = [(color, classifier.decide(m, s, victim_cost, false_cost).color)
                           for (color, _), (m, s) in zip(samples, decided)]
                pairs += answers
                if posteriors is None:
                    continue
                limit = beside_limit(score(answers), posteriors, samples)
                n_victims, n_distractors = victim_counts(samples)
                for i, weight in enumerate((len(samples), n_victims, n_distractors)):
                    expected[i] += limit["expected"][i] * weight
                    weights[i] += weight
                limits += limit["limit"][0] * len(samples)
            r = score(pairs)
            exp = ("%s, %s, %s" % (pct(expected[0] / weights[0]), pct(expected[1] / weights[1], 4),
                                   pct(expected[2] / weights[2]))) if with_oracle else "-"
            out.append("| %g | %g | %d | %s | %d | %d | %s | %s | %s |" % (
                victim_cost, false_cost, readings, pct(r["accuracy"]), r["victim_as_known"],
                r["victims_unknown"], pct(r["false_victim_rate"]), exp,
                pct(limits / weights[0]) if with_oracle else "-"))


def learnt_cost_sweep(out, per_color, seed, false_costs=(2.0, 4.0, 8.0), victim_cost=1000.0):
    """FALSE_VICTIM_COST on the robots whose cards read ROBOT_SPREAD off
    Tab 4.1, learnt (the second learnt table's robots and samples): where
    red and orange cards nearly coincide, the false victims it lets through."""
    out.append("| law | readings | %s |" % " | ".join(
        "FALSE_VICTIM_COST %g: accuracy, victims → known, false victims" % c for c in false_costs))
    out.append("|---|---|%s" % ("---|" * len(false_costs)))
    for index, law in enumerate(LAW_NAMES):
        robot = robot_periods(seed + 10 * index + 7, ROBOT_SPREAD)
        table = learnt_table(law, seed + 10 * index + 5, periods_table_us=robot)
        learnt = FeatureClassifier([table], table.references)
        for readings in (1, 2):
            samples = family_samples(per_color, seed + 10 * index + 5 + readings, law=law,
                                     readings=readings, periods_table_us=robot)
            decided = [learnt.memberships_and_shares_readings([r[:3] for r in rs])
                       for _, rs in samples]
            cells = []
            for false_cost in false_costs:
                r = score([(c, learnt.decide(m, s, victim_cost, false_cost).color)
                           for (c, _), (m, s) in zip(samples, decided)])
                cells.append("%s, %d, %s" % (pct(r["accuracy"]), r["victim_as_known"],
                                             pct(r["false_victim_rate"])))
            out.append("| %s | %d | %s |" % (law, readings, " | ".join(cells)))


def held_out_section(out, seeds, per_color=300):
    """The rows the targets are about, on seeds the classifier was neither
    built nor tuned on: victims called another known colour and false
    victims per law, realised, and expected under the exact posteriors."""
    classifier = make_classifier("default")
    out.append("| law | readings | samples | accuracy | victims → known | false victims (worst seed) "
               "| expected victims lost per victim | expected false victims |")
    out.append("|---|---|---|---|---|---|---|---|")
    for index, law in enumerate(LAW_NAMES):
        for readings in (1, 2):
            pairs, worst, lost, false, victims, distractors = [], 0.0, 0.0, 0.0, 0, 0
            for seed in seeds:
                samples = family_samples(per_color, seed + 10 * index + readings, law=law,
                                         readings=readings)
                r = evaluate(classifier, samples)
                pairs += [(c, a) for (c, _), a in zip(samples, r["answers"])]
                worst = max(worst, r["false_victim_rate"])
                limit = beside_limit(r, oracle_posteriors(law, samples), samples)
                n_victims, n_distractors = victim_counts(samples)
                lost += limit["expected"][1] * n_victims
                false += limit["expected"][2] * n_distractors
                victims += n_victims
                distractors += n_distractors
            r = score(pairs)
            out.append("| %s | %d | %d | %s | %d of %d | %s (%s) | %s | %s |" % (
                law, readings, r["n"], pct(r["accuracy"]), r["victim_as_known"], victims,
                pct(r["false_victim_rate"]), pct(worst), pct(lost / victims, 4),
                pct(false / distractors)))


def timing_section(out, readings=200):
    rows = []
    pi_like = {"edge_jitter_us": 5.0, "pin_write_us": 5.0, "call_overhead_us": 100.0}
    setups = (("sim, 2 µs edge jitter, no overheads", {"edge_jitter_us": 2.0}, None),
              ("sim, Pi-like: 5 µs jitter, 5 µs per pin write, 100 µs per edge call", pi_like, None),
              ("sim, Pi-like, budget_us 4000 (4 ms per channel)", pi_like, 4000))
    scenes = (("black card at 8 cm (longest periods)", ("black", 8.0)),
              ("white card at 2 cm (shortest periods)", ("white", 2.0)),
              ("random card, 2-8 cm, gain 0.6-1.4", None))
    for label, options, budget_us in setups:
        for scene_label, fixed in scenes:
            if budget_us and fixed != ("black", 8.0):
                continue
            hal = SimHal(seed=3, **options)
            sim = SimTCS3200(hal, scene=SimScene("black", 8.0, noise=0.03), **PINS)
            sensor = TCS3200(hal, budget_us=budget_us, **PINS) if budget_us else TCS3200(hal, **PINS)
            rng = Rng(21)
            times = []
            for _ in range(readings):
                if fixed:
                    sim.scene.color, sim.scene.distance_cm = fixed
                else:
                    sim.scene.color = rng.choice(COLORS)
                    sim.scene.distance_cm = rng.uniform(2, 8)
                    sim.scene.gain = rng.uniform(0.6, 1.4)
                sim.refresh()
                times.append(sensor.read().time_us / 1000)
            times.sort()
            rows.append((label, scene_label, times[len(times) // 2], times[int(0.99 * len(times)) - 1],
                         times[-1]))
    out.append("| setup | scene | median ms | 99th pct ms | max ms |")
    out.append("|---|---|---|---|---|")
    for row in rows:
        out.append("| %s | %s | %.1f | %.1f | %.1f |" % row)
    return rows


def period_accuracy_section(out, jitter_us=5.0, readings=100,
                            frequencies_hz=(1000, 2000, 5000, 10000, 20000, 30000, 40000,
                                            60000, 73000, 100000, 120000)):
    """The driver's frequency error on a steady square wave (forced frequency,
    no sensor noise) with Pi-like edge jitter: one channel, fresh phase each time."""
    out.append("| frequency | mean error | largest error (of %d readings) | with 2 %% of edges lost: "
               "mean | largest |" % readings)
    out.append("|---|---|---|---|---|")
    for frequency_hz in frequencies_hz:
        cells = []
        for drop in (0.0, 0.02):
            hal = SimHal(seed=3, edge_jitter_us=jitter_us, edge_drop_probability=drop)
            sim = SimTCS3200(hal, scene=SimScene("white", 2.0, forced_frequency_hz=frequency_hz),
                             **PINS)
            sensor = TCS3200(hal, **PINS)
            errors = []
            for _ in range(readings):
                sim.refresh()
                sensor.select("g")
                errors.append(sensor.read_channel("r").frequency_hz / frequency_hz - 1)
            cells += ["%+.2f %%" % (100 * sum(errors) / len(errors)),
                      "%.2f %%" % (100 * max(abs(e) for e in errors))]
        out.append("| %g kHz | %s |" % (frequency_hz / 1000, " | ".join(cells)))


def classify_cost(out):
    samples = model_samples(200, 5, 0.03)
    out.append("| classifier | µs per classification (CPython, this machine) |")
    out.append("|---|---|")
    for name in CLASSIFIERS:
        classifier = make_classifier(name)
        start = time.perf_counter()
        for _, hz in samples:
            classifier.classify_hz(hz[0], hz[1], hz[2])
        out.append("| %s | %.1f |" % (name, (time.perf_counter() - start) / len(samples) * 1e6))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--per-color", type=int, default=500,
                        help="samples per colour and per law (default 500)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--oracle", action="store_true",
                        help="also the Bayes limit and the constrained optimum of every row "
                             "(numpy, about 10 minutes)")
    parser.add_argument("--cost-sweep", action="store_true",
                        help="also the default classifier's cost trade-off (42,000 samples)")
    parser.add_argument("--held-out", default="",
                        help="comma-separated seeds: the family's rows again on them, with the "
                             "victims lost and false victims (needs numpy)")
    args = parser.parse_args(argv)
    try:
        held_out = [int(x) for x in args.held_out.split(",") if x.strip()]
    except ValueError:
        parser.error("--held-out takes comma-separated integer seeds, not %r" % args.held_out)
    out = ["# bench_color.py --per-color %d --seed %d%s%s%s" % (
        args.per_color, args.seed, " --oracle" if args.oracle else "",
        " --cost-sweep" if args.cost_sweep else "",
        " --held-out %s" % args.held_out if held_out else ""), "", "## Tab 4.1, the 14 readings", ""]
    table41_section(out)
    out += ["", "## Every distance law: 2-8 cm, gain 0.6-1.4, stray light 0-5 %, 3 % noise", ""]
    family_section(out, args.per_color, args.seed, args.oracle)
    out += ["", "## Learnt from the robot's own cards (median of %d readings at 2, 5 and 8 cm), "
                "cards as Tab 4.1" % LEARN_SAMPLES, ""]
    learnt_section(out, args.per_color, args.seed + 100, args.oracle, 0.0)
    out += ["", "## The same, on robots whose cards read %d %% off Tab 4.1 per channel"
            % round(100 * ROBOT_SPREAD), ""]
    learnt_section(out, args.per_color, args.seed + 200, args.oracle, ROBOT_SPREAD)
    out += ["", "## The three classifiers on the default law (%s), same conditions" % DEFAULT_LAW, ""]
    samples, results = model_section(out, args.per_color, args.seed + 50, NOISE)
    if args.oracle:
        fused = [(c, [hz]) for c, hz in samples]
        posteriors = oracle_posteriors(DEFAULT_LAW, fused)
        o = oracle(DEFAULT_LAW, fused, posteriors=posteriors)
        limit = beside_limit(results["default"], posteriors, fused)
        out += ["", "Bayes limit on these samples: %s (%d victims → known); at the default "
                "classifier's victim risk (%s expected per victim): %s." % (
                    pct(o["accuracy"]), o["victim_as_known"], pct(limit["expected"][1], 4),
                    pct(limit["limit"][0]))]
    out.append("")
    confusion_section(out, results["default"], "Default classifier")
    out += ["", "## Fusion against averaging (default law)", ""]
    fusion_section(out, args.per_color // 2, args.seed + 60, args.oracle)
    out += ["", "## Noise sweep (default classifier, default law, same poses)", ""]
    noise_section(out, args.per_color // 2, args.seed + 70, args.oracle)
    if args.cost_sweep:
        out += ["", "## Victim and false-victim costs (default classifier, every law, seeds 100 "
                "and 200)", ""]
        cost_sweep(out, args.oracle)
        out += ["", "The same on the learnt robots whose cards read %d %% off Tab 4.1 (VICTIM_COST "
                "1000)" % round(100 * ROBOT_SPREAD), ""]
        learnt_cost_sweep(out, args.per_color, args.seed + 200)
    if held_out:
        out += ["", "## Held-out seeds %s: the family's rows (default classifier)" % args.held_out, ""]
        held_out_section(out, held_out, args.per_color)
    out += ["", "## Tab 4.2 against Tab 4.1", ""]
    for key, value in tab42_inconsistencies().items():
        out.append("- %s: %s" % (key, value))
    out += ["", "## Reading time (R, G, B and clear, 20 % scaling)", ""]
    timing_section(out)
    out += ["", "## Frequency error of the driver, 5 µs edge jitter (1 sigma per edge)", ""]
    period_accuracy_section(out)
    out.append("")
    classify_cost(out)
    print("\n".join(out))


if __name__ == "__main__":
    main()
