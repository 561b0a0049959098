#!/usr/bin/env python3
"""Colour-recognition benchmark (issue 4): accuracy of the seed's classifiers
and the default one, on Tab 4.1 and on the sensor model, and the TCS3200
driver's reading time in the sim. Prints the Markdown tables of
docs/results.md and docs/benchmarks.md.

    python tools/bench/bench_color.py [--per-color 2000] [--seed 1] [--oracle]

Samples: distance uniform in 2-8 cm, illumination gain uniform in 0.6-1.4,
relative noise per channel per reading Gaussian with sigma 3 % (the issue's
"3 % noise"), drawn with shared.color.rng so the run is reproducible.
"""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))

from device.hal.sim import SimHal  # noqa: E402
from device.hal.sim_tcs3200 import SimScene, SimTCS3200  # noqa: E402
from device.tcs3200 import TCS3200  # noqa: E402
from shared.color import COLORS, UNKNOWN, VICTIMS, make_classifier  # noqa: E402
from shared.color.rng import Rng  # noqa: E402
from shared.color.seed import tab42_inconsistencies  # noqa: E402
from shared.color.sensor_model import SensorModel  # noqa: E402
from shared.color.table41 import tab41_readings  # noqa: E402

CLASSIFIERS = ("seed", "seed-rules", "default")
PINS = {"s0": 17, "s1": 27, "s2": 22, "s3": 23, "out": 24}


def model_samples(per_color, seed, noise, gain_range=(0.6, 1.4), distance_range=(2.0, 8.0),
                  uniform_noise=False):
    model, rng, samples = SensorModel(), Rng(seed), []
    for _ in range(per_color):
        for color in COLORS:
            distance_cm = rng.uniform(*distance_range)
            gain = rng.uniform(*gain_range)
            samples.append((color, model.channels_hz(color, distance_cm, gain, noise=noise, rng=rng,
                                                     uniform_noise=uniform_noise)))
    return samples


def averaged_samples(per_color, seed, noise, readings):
    """What the colour service classifies: the mean of `readings` readings of
    one card at one distance and gain, each with its own noise."""
    model, rng, samples = SensorModel(), Rng(seed), []
    for _ in range(per_color):
        for color in COLORS:
            distance_cm = rng.uniform(2.0, 8.0)
            gain = rng.uniform(0.6, 1.4)
            parts = [model.channels_hz(color, distance_cm, gain, noise=noise, rng=rng)
                     for _ in range(readings)]
            samples.append((color, tuple(sum(p[i] for p in parts) / readings for i in range(4))))
    return samples


def evaluate(classifier, samples):
    confusion = {}
    for color, hz in samples:
        got = classifier.classify_hz(hz[0], hz[1], hz[2]).color
        confusion[(color, got)] = confusion.get((color, got), 0) + 1
    n = len(samples)
    correct = sum(v for (a, b), v in confusion.items() if a == b)
    unknown = sum(v for (a, b), v in confusion.items() if b == UNKNOWN)
    victims_unknown = sum(v for (a, b), v in confusion.items() if a in VICTIMS and b == UNKNOWN)
    victim_as_known = sum(v for (a, b), v in confusion.items()
                          if a in VICTIMS and b not in (a, UNKNOWN))
    distractors = sum(1 for c, _ in samples if c not in VICTIMS)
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


def oracle_accuracy(per_color, seed, noise):
    """The best any classifier could do on these samples: a Bayes classifier
    that knows the sensor model exactly (likelihood integrated over distance
    and gain on a grid). Needs numpy."""
    import numpy as np
    model = SensorModel()
    distances, gains = np.linspace(2, 8, 121), np.linspace(0.6, 1.4, 41)
    means = {c: np.log(np.array([[model.reflected_hz(c, d, g) for g in gains] for d in distances]))
             .reshape(-1, 3) for c in COLORS}
    samples = model_samples(per_color, seed, noise)
    x = np.log(np.array([hz[:3] for _, hz in samples]))
    sigma = np.log1p(noise)
    likelihood = np.array([np.exp(-0.5 * ((x[:, None, :] - means[c][None]) ** 2).sum(-1)
                                  / sigma ** 2).mean(1) for c in COLORS])
    guesses = [COLORS[i] for i in likelihood.argmax(0)]
    right = sum(g == c for g, (c, _) in zip(guesses, samples))
    victim_as_known = sum(c in VICTIMS and g != c for g, (c, _) in zip(guesses, samples))
    black_purple = sum({c, g} == {"black", "purple"} for g, (c, _) in zip(guesses, samples))
    return right / len(samples), victim_as_known, len(samples), black_purple


def veto_sweep(out, vetoes=(0.0005, 0.001, 0.002, 0.005, 0.01), seeds=range(100, 110),
               per_color=1000):
    """How the default classifier's VICTIM_VETO trades accuracy for victims
    kept, on samples apart from the other tables' (the seeds it was chosen on)."""
    classifier = make_classifier("default")
    decided = []
    for seed in seeds:
        for color, hz in model_samples(per_color, seed, 0.03):
            decided.append((color, classifier.memberships_and_shares(hz[0], hz[1], hz[2])))
    out.append("| VICTIM_VETO | accuracy | victims → known | victims → unknown | false victims |")
    out.append("|---|---|---|---|---|")
    for veto in vetoes:
        samples = [(color, classifier.decide(m, s, veto).color) for color, (m, s) in decided]
        n = len(samples)
        victims = sum(1 for c, _ in samples if c in VICTIMS)
        out.append("| %s | %s | %d | %d | %s |" % (
            pct(veto, 2), pct(sum(1 for c, g in samples if c == g) / n),
            sum(1 for c, g in samples if c in VICTIMS and g not in (c, UNKNOWN)),
            sum(1 for c, g in samples if c in VICTIMS and g == UNKNOWN),
            pct(sum(1 for c, g in samples if c not in VICTIMS and g in VICTIMS) / (n - victims))))
    return len(decided)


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
    parser.add_argument("--per-color", type=int, default=2000, help="samples per colour (default 2000)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--oracle", action="store_true", help="also the Bayes bound (numpy, ~1 min)")
    parser.add_argument("--veto-sweep", action="store_true",
                        help="also the default classifier's victim-veto trade-off (70,000 samples)")
    args = parser.parse_args(argv)
    out = ["# bench_color.py --per-color %d --seed %d" % (args.per_color, args.seed), "",
           "## Tab 4.1, the 14 readings", ""]
    table41_section(out)
    out += ["", "## Sensor model, distance 2-8 cm, gain 0.6-1.4, 3 % noise", ""]
    samples, results = model_section(out, args.per_color, args.seed, 0.03)
    out.append("")
    confusion_section(out, results["default"], "Default classifier")
    out.append("")
    confusion_section(out, results["seed"], "Seed classifier")
    out += ["", "## Noise sweep (default classifier, same distances and gains)", "",
            "| noise per channel | accuracy | victims → known | victims → unknown | false victims |",
            "|---|---|---|---|---|"]
    for noise, uniform in ((0.01, False), (0.02, False), (0.03, False), (0.05, False), (0.03, True)):
        r = evaluate(make_classifier("default"), model_samples(args.per_color // 2, args.seed + 1, noise,
                                                               uniform_noise=uniform))
        label = "uniform +-%s" % pct(noise, 0) if uniform else "Gaussian %s" % pct(noise, 0)
        out.append("| %s | %s | %d | %d | %s |" % (label, pct(r["accuracy"]), r["victim_as_known"],
                                                   r["victims_unknown"], pct(r["false_victim_rate"])))
    out += ["", "## The colour service: readings averaged per result (3 % noise per reading)", "",
            "| readings per result | accuracy | victims → known | victims → unknown "
            "| false victims |", "|---|---|---|---|---|"]
    for readings in (1, 2, 3):
        r = evaluate(make_classifier("default"),
                     averaged_samples(args.per_color // 2, args.seed + 3, 0.03, readings))
        out.append("| %d | %s | %d | %d | %s |" % (
            readings, pct(r["accuracy"]), r["victim_as_known"],
            r["victims_unknown"], pct(r["false_victim_rate"])))
    if args.oracle:
        out += ["", "Bayes classifier that knows the model exactly (it has no 'unknown'), "
                    "300 samples per colour per seed:", "",
                "| seed | accuracy | victims → another colour | black ↔ purple errors | samples |",
                "|---|---|---|---|---|"]
        totals = [0.0, 0, 0, 0]
        for seed in (args.seed + 2, 10, 11, 12, 13):
            accuracy, victims, n, black_purple = oracle_accuracy(300, seed, 0.03)
            out.append("| %d | %s | %d | %d of %d errors | %d |" % (
                seed, pct(accuracy), victims, black_purple, round((1 - accuracy) * n), n))
            totals = [totals[0] + accuracy * n, totals[1] + victims, totals[2] + n,
                      totals[3] + black_purple]
        out.append("| all | %s | %d | %d | %d |" % (pct(totals[0] / totals[2]), totals[1],
                                                     totals[3], totals[2]))
    if args.veto_sweep:
        out += ["", "## Victim veto (default classifier, seeds 100-109, 3 % noise)", ""]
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
