#!/usr/bin/env python3
"""Colour-recognition benchmark (issues 4 and 10): accuracy of the seed's
classifiers and the default one, on Tab 4.1 and on every distance law of the
sensor model, each beside its Bayes limit; the built-in table against one
learnt from each law's own cards; fusion of several readings; and the
TCS3200 driver's reading time in the sim. Prints the Markdown tables of
docs/results.md and docs/benchmarks.md.

    python tools/bench/bench_color.py [--per-color 500] [--seed 1] [--oracle] [--veto-sweep]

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
from shared.color.default_classifier import FeatureClassifier, STRAY_MAX, VICTIM_VETO  # noqa: E402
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
    return {"n": n, "accuracy": correct / n, "unknown": unknown, "victims_unknown": victims_unknown,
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


def oracle_posteriors(law, samples, noise=NOISE, stray_max=STRAY_MAX, grid=(31, 17, 7),
                      periods_table_us=None):
    """The exact posteriors P(colour | readings) of every sample, equal priors:
    what a classifier that knows the model (its law, the priors of distance,
    gain and stray light, the noise) believes, by the joint likelihood of a
    sample's readings integrated over a grid of poses. A numpy array, one row
    per sample, one column per colour of COLORS. Needs numpy.
    The grid (distance x gain x stray) is converged: on 2,100 samples of the
    disc law, 121 x 65 x 21 poses give the same accuracy within 0.05 %."""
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
        d2 = (chunk ** 2).sum(-1)[:, None] - 2 * chunk @ flat.T + mean_norm2[None]
        exponent = (-scale * d2).reshape(len(chunk), len(COLORS), poses)
        top = exponent.max(-1, keepdims=True)
        log_likelihood = top[..., 0] + np.log(np.exp(exponent - top).mean(-1))
        shares = np.exp(log_likelihood - log_likelihood.max(1, keepdims=True))
        out.append(shares / shares.sum(1, keepdims=True))
    return np.concatenate(out)


def oracle(law, samples, noise=NOISE, stray_max=STRAY_MAX, grid=(31, 17, 7),
           victim_veto=VICTIM_VETO, periods_table_us=None, posteriors=None):
    """The best any classifier can do on these samples, without a victim
    constraint: the Bayes classifier on the exact posteriors
    (oracle_posteriors). Returns (its score, with no "unknown": the Bayes
    limit of accuracy; its score under a victim veto of `victim_veto` on the
    exact posteriors: a distractor is not called while a victim keeps that
    share). The limit under the victims' own row is constrained_curve's."""
    if posteriors is None:
        posteriors = oracle_posteriors(law, samples, noise, stray_max, grid, periods_table_us)
    victims = [COLORS.index(v) for v in VICTIMS]
    pairs, vetoed = [], []
    for i, k in enumerate(posteriors.argmax(1)):
        color, guess = samples[i][0], COLORS[k]
        pairs.append((color, guess))
        if guess not in VICTIMS and posteriors[i, victims].max() >= victim_veto:
            guess = UNKNOWN
        vetoed.append((color, guess))
    return score(pairs), score(vetoed)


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


LAMBDAS = (0.0,) + tuple(10 ** (k / 8.0) for k in range(-16, 57))   # 0, then 0.01 .. 1e7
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
    victim) and false victims of at most false_target (per distractor): the
    best accuracy of a rule on the curve within them (reached by that rule),
    and the Lagrangian bound that no rule within them can exceed. The rule
    at (lambda_v, lambda_f) maximises the sum over samples of P(right) -
    lambda_v P(lost) - lambda_f P(false), so any rule R within the limits has
    N A_R <= N A + lambda_v (n_victims victim_rate - n_victims L)
    + lambda_f (n_distractors false_target - n_distractors F); the bound is
    the least of these over the curve."""
    n = float(n_victims + n_distractors)
    reached = max([a for _, _, a, l, _ in curve if l <= victim_rate] or [0.0])
    bound = min(a + (lambda_v * n_victims * (victim_rate - l)
                     + lambda_f * n_distractors * (false_target - f)) / n
                for lambda_v, lambda_f, a, l, f in curve)
    return reached, bound


def target_marks(result, accuracy_target):
    """Whether one row meets the issue's targets: accuracy, victims called
    another known colour, false victims."""
    ok = (result["accuracy"] >= accuracy_target and result["victim_as_known"] == 0
          and result["false_victim_rate"] <= 0.005)
    return "yes" if ok else "no"


def family_section(out, per_color, seed, with_oracle):
    """Every law of the family with the built-in table (Tab 4.1), single
    readings and 2 fused, beside the law's Bayes limit."""
    builtin = make_classifier("default")
    out.append("| law | readings | accuracy | Bayes limit | Bayes with the veto | victims → known "
               "(limit's, with the veto) | victims → unknown | false victims | meets targets |")
    out.append("|---|---|---|---|---|---|---|---|---|")
    for index, law in enumerate(LAW_NAMES):
        for readings, target in ((1, 0.98), (2, 0.993)):
            samples = family_samples(per_color, seed + 10 * index + readings, law=law, readings=readings)
            r = evaluate(builtin, samples)
            o, v = oracle(law, samples) if with_oracle else (None, None)
            out.append("| %s | %d | %s | %s | %s | %d%s | %d | %s | %s |" % (
                law, readings, pct(r["accuracy"]), pct(o["accuracy"]) if o else "-",
                pct(v["accuracy"]) if v else "-", r["victim_as_known"],
                " (%d, %d)" % (o["victim_as_known"], v["victim_as_known"]) if o else "",
                r["victims_unknown"], pct(r["false_victim_rate"]), target_marks(r, target)))


def learnt_section(out, per_color, seed, with_oracle, spread):
    """The built-in table against one learnt from the robot's own cards
    (`alex color learn NAME --distances 2,5,8` for every colour), on each
    law; the robot's cards are Tab 4.1's (spread 0) or differ from them."""
    out.append("| law | readings | built-in table | learnt | Bayes limit | Bayes with the veto "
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
            o, v = oracle(law, samples, periods_table_us=robot) if with_oracle else (None, None)
            out.append("| %s | %d | %s | %s | %s | %s | %d, %d | %s, %s | %s |" % (
                law, readings, pct(b["accuracy"]), pct(l["accuracy"]),
                pct(o["accuracy"]) if o else "-", pct(v["accuracy"]) if v else "-",
                b["victim_as_known"], l["victim_as_known"],
                pct(b["false_victim_rate"]), pct(l["false_victim_rate"]), weights))


def fusion_section(out, per_color, seed, with_oracle):
    """Joint likelihood against the old service's arithmetic mean of Hz, on
    the default law: the same readings, 1 to 3 per result."""
    classifier = make_classifier("default")
    out.append("| readings per result | fused (joint likelihood) | Bayes limit | Bayes with the veto "
               "| victims → known | false victims | mean of Hz, classified as one reading "
               "| victims → known |")
    out.append("|---|---|---|---|---|---|---|---|")
    for readings in (1, 2, 3):
        samples = family_samples(per_color, seed + readings, readings=readings)
        fused = evaluate(classifier, samples)
        mean = evaluate(classifier, [(c, tuple(sum(r[i] for r in rs) / readings for i in range(4)))
                                     for c, rs in samples])
        o, v = oracle(DEFAULT_LAW, samples) if with_oracle else (None, None)
        out.append("| %d | %s | %s | %s | %d | %s | %s | %d |" % (
            readings, pct(fused["accuracy"]), pct(o["accuracy"]) if o else "-",
            pct(v["accuracy"]) if v else "-", fused["victim_as_known"],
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
        o = oracle(DEFAULT_LAW, samples, noise=noise)[0] if with_oracle and not uniform else None
        label = "uniform +-%s" % pct(noise, 0) if uniform else "Gaussian %s" % pct(noise, 0)
        out.append("| %s | %s | %s | %d | %d | %s |" % (
            label, pct(r["accuracy"]), pct(o["accuracy"]) if o else "-", r["victim_as_known"],
            r["victims_unknown"], pct(r["false_victim_rate"])))


def veto_sweep(out, vetoes=(0.0005, 0.001, 0.002, 0.005, 0.01, 0.02), seed=100, per_color=300):
    """How the default classifier's VICTIM_VETO trades accuracy for victims
    kept, over the whole family, on samples apart from the other tables'
    (seeds from 100: the ones it was chosen on)."""
    classifier = make_classifier("default")
    out.append("| VICTIM_VETO | readings | accuracy | victims → known | victims → unknown "
               "| false victims |")
    out.append("|---|---|---|---|---|---|")
    for readings in (1, 2):
        decided = []
        for index, law in enumerate(LAW_NAMES):
            for color, rs in family_samples(per_color, seed + 10 * index + readings, law=law,
                                            readings=readings):
                decided.append((color, classifier.memberships_and_shares_readings(
                    [r[:3] for r in rs])))
        for veto in vetoes:
            r = score([(color, classifier.decide(m, s, veto).color) for color, (m, s) in decided])
            out.append("| %s | %d | %s | %d | %d | %s |" % (
                pct(veto, 2), readings, pct(r["accuracy"]), r["victim_as_known"],
                r["victims_unknown"], pct(r["false_victim_rate"])))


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
                        help="also the Bayes limit of every law (numpy, about a minute)")
    parser.add_argument("--veto-sweep", action="store_true",
                        help="also the default classifier's victim-veto trade-off (21,000 samples)")
    args = parser.parse_args(argv)
    out = ["# bench_color.py --per-color %d --seed %d%s%s" % (
        args.per_color, args.seed, " --oracle" if args.oracle else "",
        " --veto-sweep" if args.veto_sweep else ""), "", "## Tab 4.1, the 14 readings", ""]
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
        o, v = oracle(DEFAULT_LAW, [(c, [hz]) for c, hz in samples])
        out += ["", "Bayes limit on these samples: %s (%d victims → known); with the veto: %s."
                % (pct(o["accuracy"]), o["victim_as_known"], pct(v["accuracy"]))]
    out.append("")
    confusion_section(out, results["default"], "Default classifier")
    out += ["", "## Fusion against averaging (default law)", ""]
    fusion_section(out, args.per_color // 2, args.seed + 60, args.oracle)
    out += ["", "## Noise sweep (default classifier, default law, same poses)", ""]
    noise_section(out, args.per_color // 2, args.seed + 70, args.oracle)
    if args.veto_sweep:
        out += ["", "## Victim veto (default classifier, every law, seeds from 100)", ""]
        veto_sweep(out)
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
