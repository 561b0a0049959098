"""The colour classifiers against the seed's Tab 4.1 and the sensor model's
family of distance laws. These assert rules (fusion never loses confidence,
learnt beats the table on its own robot, victims are not given away), on
small seeded samples; the headline figures are tools/bench/bench_color.py's
(docs/results.md)."""
import pytest

from conftest import run_micropython, require_module
from shared.color import COLORS, UNKNOWN, VICTIMS, make_classifier
from shared.color.color_table import ColorTable, builtin_table
from shared.color.default_classifier import FeatureClassifier
from shared.color.laws import LAW_NAMES
from shared.color.features import References, periods_to_hz, reexpress, tab41_references
from shared.color.rng import Rng
from shared.color.seed import SeedRuleClassifier, matrix_rank, tab42_inconsistencies, tab42_matrix
from shared.color.sensor_model import SensorModel
from shared.color.table41 import TAB41_PERIODS_US, tab41_readings


def score(classifier, samples):
    counts = {"n": 0, "correct": 0, "unknown": 0, "victim_as_known": 0, "false_victim": 0,
              "distractors": 0}
    for color, hz in samples:
        got = classifier.classify_hz(*hz[:3]).color
        counts["n"] += 1
        counts["correct"] += got == color
        counts["unknown"] += got == UNKNOWN
        if color in VICTIMS:
            counts["victim_as_known"] += got not in (color, UNKNOWN)
        else:
            counts["distractors"] += 1
            counts["false_victim"] += got in VICTIMS
    return counts


def model_samples(per_color, seed, noise=0.03):
    """Distance uniform 2-8 cm, illumination gain 0.6-1.4, relative noise."""
    model, rng, out = SensorModel(), Rng(seed), []
    for _ in range(per_color):
        for color in COLORS:
            hz = model.channels_hz(color, rng.uniform(2, 8), rng.uniform(0.6, 1.4), noise=noise, rng=rng)
            out.append((color, hz))
    return out


def test_default_classifier_gets_all_14_tab41_readings():
    classifier = make_classifier("default")
    for color, distance_cm, periods in tab41_readings():
        result = classifier.classify_periods_us(*periods)
        assert result.color == color, (color, distance_cm, result)
        assert result.memberships[color] == pytest.approx(1.0) and result.confidence > 0.4


def test_seed_classifier_fails_where_the_benchmark_says():
    seed = make_classifier("seed")
    wrong = [(c, d) for c, d, p in tab41_readings() if seed.classify_periods_us(*p).color != c]
    # Its triangles overlap: green and red at 2 cm, orange at 8 cm (docs/results.md).
    assert wrong == [("green", 2), ("red", 2), ("orange", 8)]


def test_seed_rules_cannot_tell_green_from_white():
    rules = make_classifier("seed-rules")
    for color, distance_cm, periods in tab41_readings():
        memberships = rules.classify_periods_us(*periods).memberships
        assert memberships["green"] == memberships["white"]
    white_near = rules.classify_periods_us(*TAB41_PERIODS_US["white"][1])
    assert white_near.color != "white"


def test_tab42_rank_and_inconsistencies_are_computed():
    assert matrix_rank([[1, 0], [0, 1]]) == 2 and matrix_rank([[1, 2], [2, 4]]) == 1
    found = tab42_inconsistencies()
    # 4.3 says rank 6; the matrix's rank is 4 (each channel's three columns
    # sum to 1 and HIGH is never used); 6 is the number of distinct rules.
    assert found["rank"] == matrix_rank(tab42_matrix()) == 4
    assert found["distinct_rules"] == 6
    assert found["identical_rules"] == [("green", "white")]
    assert ("r", "LOW", "black", "red") in found["same_level_disjoint"]
    assert ("g", "MED", "green", "white") in found["same_level_disjoint"]
    assert found["unused_levels"] == [("r", "HIGH"), ("g", "HIGH"), ("b", "HIGH")]
    # green is dimmer than orange under the red filter at every distance, yet ranks higher
    assert ("r", "green", "MED", "orange", "LOW") in found["order_violations"]


@pytest.mark.parametrize("law", LAW_NAMES)
def test_noise_free_readings_anywhere_in_the_family_give_no_victim_away(law):
    """Every card, 2-8 cm, the tolerated lighting and stray light, on every
    distance law: a victim is never called another known colour, a
    distractor never a victim. (A dim purple with stray light may pass for
    black: they share a chromaticity; that costs accuracy, not a victim.)"""
    classifier, model = make_classifier("default"), SensorModel(law=law)
    right = total = 0
    for color in COLORS:
        for step in range(7):
            for gain in (0.6, 1.0, 1.4):
                for stray in (0.0, 0.05):
                    hz = model.channels_hz(color, 2.0 + step, gain, stray=stray)
                    got = classifier.classify_hz(*hz[:3]).color
                    total += 1
                    right += got == color
                    if color in VICTIMS:
                        assert got in (color, UNKNOWN), (color, step, gain, stray, got)
                    else:
                        assert got not in VICTIMS, (color, step, gain, stray, got)
    assert right > 0.9 * total


def test_seed_is_far_worse_on_the_same_samples():
    samples = model_samples(60, seed=12)
    seed, default = score(make_classifier("seed"), samples), score(make_classifier("default"), samples)
    assert seed["correct"] < default["correct"] - 0.2 * default["n"]
    assert seed["victim_as_known"] > 0


def test_lighting_cancels_in_the_features():
    classifier = make_classifier("default")
    hz = periods_to_hz(TAB41_PERIODS_US["green"][0])
    for gain in (0.65, 1.0, 1.35):
        assert classifier.classify_hz(*(gain * f for f in hz)).color == "green"


def test_unknown_when_nothing_fires():
    # a saturated yellow: lots of red and green, almost no blue; no table colour
    result = make_classifier("default").classify_hz(15000.0, 14000.0, 2000.0)
    assert result.color == UNKNOWN
    assert max(result.memberships.values()) < 0.3


def test_unknown_when_two_colours_tie():
    # two names learnt from the same card: nothing can tell them apart
    table = ColorTable(tab41_references())
    for name in ("twin_a", "twin_b"):
        table.add(name, periods_to_hz(TAB41_PERIODS_US["red"][1]))
    result = make_classifier("default", tables=[table]).classify_periods_us(
        *TAB41_PERIODS_US["red"][1])
    assert result.memberships["twin_a"] == result.memberships["twin_b"] > 0.9
    assert result.color == UNKNOWN


def test_a_victim_is_never_ruled_out_while_it_still_fires():
    """From the orange card towards the red one: orange is called only when
    it is VICTIM_COST times likelier than red, red only when its share beats
    FALSE_VICTIM_COST times orange's; in between the answer is "unknown"."""
    from shared.color.default_classifier import FALSE_VICTIM_COST, VICTIM_COST
    classifier = make_classifier("default")
    orange = periods_to_hz(TAB41_PERIODS_US["orange"][0])
    red = periods_to_hz(TAB41_PERIODS_US["red"][0])
    answers = set()
    for step in range(81):
        t = step / 80
        hz = [o ** (1 - t) * r ** t for o, r in zip(orange, red)]
        memberships, shares = classifier.memberships_and_shares(*hz)
        result = classifier.classify_hz(*hz)
        assert result.color in ("orange", "red", UNKNOWN)
        assert sum(shares.values()) == pytest.approx(1.0)
        answers.add(result.color)
        if shares["orange"] > shares["red"] and shares["red"] * VICTIM_COST >= shares["orange"]:
            assert result.color == UNKNOWN          # red still explains it: not ruled out
        if result.color == "orange":
            assert shares["orange"] > VICTIM_COST * (shares["red"] + shares["green"])
        if result.color == "red":
            assert shares["red"] > FALSE_VICTIM_COST * (1.0 - shares["red"] - shares["green"])
    assert answers == {"orange", UNKNOWN, "red"}


def test_a_dim_purple_and_a_lit_black_are_told_apart_by_how_likely_they_are():
    """Where the fuzzy sets of black and purple overlap, the likelihood learnt
    from the table decides: black's own readings at their brightest, and
    purple's far reading under the dimmest tolerated lamp, are both possible
    for either colour but far likelier for their own (the sensor model's
    exact posteriors, on a fine grid of poses: 0.94 and 0.83)."""
    classifier = make_classifier("default")
    black_lit = [1.35 * f for f in periods_to_hz(TAB41_PERIODS_US["black"][1])]
    purple_dim = [0.65 * f for f in periods_to_hz(TAB41_PERIODS_US["purple"][0])]
    for hz, colour in ((black_lit, "black"), (purple_dim, "purple")):
        memberships, shares = classifier.memberships_and_shares(*hz)
        assert classifier.classify_hz(*hz).color == colour
        assert shares[colour] > 0.8


def bench():
    import sys
    from conftest import REPO_ROOT
    sys.path.insert(0, str(REPO_ROOT / "tools" / "bench"))
    try:
        import bench_color
    finally:
        sys.path.pop(0)
    return bench_color


def fused_score(classifier, samples):
    return score_answers([(color, classifier.classify_readings_hz([r[:3] for r in readings]).color)
                          for color, readings in samples])


def score_answers(pairs):
    return {"correct": sum(1 for c, g in pairs if c == g), "n": len(pairs),
            "victim_as_known": sum(1 for c, g in pairs if c in VICTIMS and g not in (c, UNKNOWN))}


@pytest.mark.parametrize("color", COLORS)
def test_n_identical_readings_are_at_least_as_confident_as_one(color):
    classifier = make_classifier("default")
    for distance_cm, periods in zip((8, 2), TAB41_PERIODS_US[color]):
        for gain in (0.7, 1.3):
            hz = [gain * f for f in periods_to_hz(periods)]
            one = classifier.classify_hz(*hz)
            for n in (2, 3, 5):
                fused = classifier.classify_readings_hz([hz] * n)
                assert fused.color == one.color
                assert fused.confidence >= one.confidence - 1e-12


def test_fusion_is_the_joint_likelihood_not_a_vote():
    """Two readings fuse into one answer whatever their order, and a reading
    between two colours, seen twice, is not the vote of two single answers."""
    classifier = make_classifier("default")
    a = periods_to_hz(TAB41_PERIODS_US["red"][0])
    b = [1.02 * f for f in a]
    assert classifier.classify_readings_hz([a, b]) == classifier.classify_readings_hz([b, a])
    # from orange towards red: where one reading is vetoed ("unknown", red
    # still plausible), two of the same card are sure enough to answer
    orange, red = periods_to_hz(TAB41_PERIODS_US["orange"][0]), a
    changed = 0
    for step in range(41):
        t = step / 40
        hz = [o ** (1 - t) * r ** t for o, r in zip(orange, red)]
        one, two = classifier.classify_hz(*hz), classifier.classify_readings_hz([hz, hz])
        if one.color == UNKNOWN and two.color != UNKNOWN:
            changed += 1
    assert changed > 0
    with pytest.raises(ValueError):
        classifier.classify_readings_hz([])


def test_two_fused_readings_beat_one_on_every_law():
    bench_color = bench()
    classifier = make_classifier("default")
    for index, law in enumerate(LAW_NAMES):
        one = fused_score(classifier, bench_color.family_samples(40, 300 + index, law=law))
        two = fused_score(classifier, bench_color.family_samples(40, 300 + index, law=law, readings=2))
        assert two["correct"] > one["correct"], law
        assert two["victim_as_known"] <= one["victim_as_known"]


def test_learnt_tables_pick_the_law_their_cards_follow():
    bench_color = bench()
    for index, law in enumerate(LAW_NAMES):
        table = bench_color.learnt_table(law, 400 + index)
        weights = dict(FeatureClassifier([table], table.references).law_weights[0])
        assert max(weights, key=weights.get) == law and weights[law] > 0.9
    # two distances say nothing about the law: every law keeps its weight
    assert len(make_classifier("default").law_weights[0]) == len(LAW_NAMES)


@pytest.mark.parametrize("law", ("offset-square", "exponential"))
def test_learnt_from_the_robots_own_cards_beats_the_built_in_table(law):
    """On a robot whose cards are not the seed's (5 % off per channel), the
    colours learnt at 2, 5 and 8 cm beat Tab 4.1, under the same calibration."""
    bench_color = bench()
    robot = bench_color.robot_periods(17, bench_color.ROBOT_SPREAD)
    table = bench_color.learnt_table(law, 18, periods_table_us=robot)
    learnt = FeatureClassifier([table], table.references)
    builtin = FeatureClassifier(None, table.references)
    samples = bench_color.family_samples(30, 19, law=law, periods_table_us=robot)
    scored_learnt, scored_builtin = fused_score(learnt, samples), fused_score(builtin, samples)
    assert scored_learnt["correct"] > scored_builtin["correct"]
    assert scored_learnt["victim_as_known"] <= scored_builtin["victim_as_known"]


def test_learnt_colour_from_a_user_table_under_other_references():
    # A sensor twice as sensitive, with 300 Hz of stray light, learns yellow.
    user_refs = References((300.0, 300.0, 300.0),
                           tuple(300 + 2 * f for f in tab41_references().white_hz))
    table = ColorTable(user_refs)
    for distance_scale in (1.0, 0.6, 0.35):
        table.add("yellow", [300 + 2 * distance_scale * f for f in (15000.0, 14000.0, 2000.0)])
    classifier = make_classifier("default", tables=[builtin_table(), table], references=user_refs)
    assert classifier.classify_hz(300 + 2 * 0.8 * 15000, 300 + 2 * 0.8 * 14000,
                                  300 + 2 * 0.8 * 2000).color == "yellow"
    # and a Tab 4.1 card seen through that sensor is still itself
    red_there = reexpress(periods_to_hz(TAB41_PERIODS_US["red"][1]), tab41_references(), user_refs)
    assert classifier.classify_hz(*red_there).color == "red"


def test_unknown_classifier_name():
    with pytest.raises(ValueError):
        make_classifier("neural")


def test_same_answers_under_micropython(micropython):
    script = ("from shared.color import make_classifier\n"
              "from shared.color.table41 import tab41_readings\n"
              "for name in ('default', 'seed', 'seed-rules'):\n"
              "    c = make_classifier(name)\n"
              "    print(name, [c.classify_periods_us(*p).color for _, _, p in tab41_readings()])\n")
    result = run_micropython(micropython, script)
    assert result.returncode == 0, result.stderr
    for line in result.stdout.strip().split("\n"):
        name = line.split(" ")[0]
        classifier = make_classifier(name)
        expected = [classifier.classify_periods_us(*p).color for _, _, p in tab41_readings()]
        assert line == "%s %r" % (name, expected)


def test_the_bayes_oracle_is_the_limit_of_the_default_classifier():
    """The benchmark's oracle knows the model exactly and never answers
    "unknown": on a small sample of two laws it is at least as accurate as
    the default classifier."""
    require_module("numpy")
    bench_color = bench()
    classifier = make_classifier("default")
    for index, law in enumerate(("offset-square", "square-stray")):
        samples = bench_color.family_samples(30, 600 + index, law=law)
        limit = bench_color.oracle(law, samples, grid=(13, 9, 5))
        ours = bench_color.evaluate(classifier, samples)
        assert limit["accuracy"] >= ours["accuracy"]
        assert limit["unknown"] == 0


def small_oracle(law="offset-square", seed=610, per_color=30, readings=1):
    bench_color = bench()
    samples = bench_color.family_samples(per_color, seed, law=law, readings=readings)
    posteriors = bench_color.oracle_posteriors(law, samples, grid=(13, 9, 5))
    n_victims, n_distractors = bench_color.victim_counts(samples)
    return bench_color, samples, posteriors, bench_color.label_risks(posteriors), n_victims, \
        n_distractors


def test_the_constrained_optimum_without_costs_is_the_plain_bayes_limit():
    require_module("numpy")
    bench_color, samples, posteriors, risks, n_victims, n_distractors = small_oracle()
    answers = bench_color.constrained_answers(risks, 0.0, 0.0)
    assert list(answers) == list(posteriors.argmax(1))
    plain = bench_color.oracle("offset-square", samples, posteriors=posteriors)
    assert bench_color.score([(c, bench_color.LABELS[k]) for (c, _), k in
                              zip(samples, answers)])["accuracy"] == plain["accuracy"]
    accuracy, lost, false = bench_color.expected_measures(risks, answers, n_victims, n_distractors)
    assert accuracy == pytest.approx(posteriors.max(1).mean())
    curve = bench_color.constrained_curve(risks, n_victims, n_distractors)
    assert curve[0][0] == 0.0 and curve[0][2] == pytest.approx(accuracy)


def test_the_constrained_optimum_falls_as_victims_cost_more():
    """Expected accuracy and expected victims lost never rise with lambda_v
    (lambda_f fixed), and the rule at a high enough cost gives none away."""
    require_module("numpy")
    bench_color, samples, posteriors, risks, n_victims, n_distractors = small_oracle(readings=1)
    for lambda_f in (0.0, 2.0):
        previous = None
        for lambda_v in bench_color.LAMBDAS:
            now = bench_color.expected_measures(
                risks, bench_color.constrained_answers(risks, lambda_v, lambda_f), n_victims,
                n_distractors)
            if previous is not None:
                assert now[0] <= previous[0] + 1e-12
                assert now[1] <= previous[1] + 1e-12
            previous = now
        assert previous[1] < 1e-6


def test_no_rule_beats_the_constrained_optimum_at_its_own_risk():
    """The Lagrangian rule maximises P(right) - lambda_v P(lost) - lambda_f
    P(false) sample by sample, so no other answers (the default classifier's,
    a victim veto on the same posteriors, answers at random) score more under
    any lambda; and a rule's expected accuracy is within the limit's bound at
    its own victim risk."""
    np = require_module("numpy")
    bench_color, samples, posteriors, risks, n_victims, n_distractors = small_oracle(
        law="exponential", seed=620)
    classifier = make_classifier("default")
    ours = bench_color.evaluate(classifier, samples)
    victims = [COLORS.index(v) for v in VICTIMS]
    veto = np.where(posteriors[:, victims].max(1) >= 0.001, len(COLORS), posteriors.argmax(1))
    veto = np.where(np.isin(posteriors.argmax(1), victims), posteriors.argmax(1), veto)
    rng = Rng(5)
    others = {"default": np.array([bench_color.LABELS.index(a) for a in ours["answers"]]),
              "veto": veto,
              "random": np.array([rng.next_u32() % len(bench_color.LABELS) for _ in samples])}
    right, lost, false = risks
    rows = np.arange(len(samples))
    for lambda_v in (0.0, 1.0, 30.0, 1000.0):
        for lambda_f in (0.0, 2.0):
            best = bench_color.constrained_answers(risks, lambda_v, lambda_f)
            objective = (right - lambda_v * lost - lambda_f * false)[rows, best].sum()
            for name, answers in others.items():
                assert (right - lambda_v * lost - lambda_f * false)[rows, answers].sum() \
                    <= objective + 1e-9, (name, lambda_v, lambda_f)
    limit = bench_color.beside_limit(ours, posteriors, samples)
    accuracy, victim_rate, false_rate = limit["expected"]
    reached, bound = limit["limit"]
    assert reached <= bound + 1e-12
    if false_rate <= bench_color.FALSE_VICTIM_TARGET:
        assert accuracy <= bound + 1e-12


@pytest.mark.parametrize("readings", (1, 2))
def test_no_victim_given_away_and_few_false_victims_on_a_seeded_sample(readings):
    """The issue's rows on a fixed seeded sample of every law (not the
    benchmark's or the tuning's seeds): no victim called another known
    colour on any law, false victims within 0.5 % over the five (200
    distractors of one law are too few to tell 0.5 % from 1 %)."""
    bench_color = bench()
    classifier = make_classifier("default")
    false_victims = distractors = 0
    for index, law in enumerate(LAW_NAMES):
        samples = bench_color.family_samples(40, 700 + 10 * index + readings, law=law,
                                             readings=readings)
        r = bench_color.evaluate(classifier, samples)
        assert r["victim_as_known"] == 0, law
        false_victims += r["false_victims"]
        distractors += bench_color.victim_counts(samples)[1]
    assert distractors == 5 * 40 * 5
    assert false_victims <= 0.005 * distractors


def test_the_normal_interval_is_accurate_far_into_both_tails():
    """log(Phi(b) - Phi(a)), the lamp convolved with the brightness noise:
    against math.erf where that is exact enough, and against the tail's
    asymptotic form where erf has run out of digits."""
    import math
    from shared.color.default_classifier import log_normal_interval

    def phi(x):
        return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))
    for a, b in ((-1.0, 1.0), (-3.0, 0.5), (0.2, 0.3), (2.0, 3.0), (-3.0, -2.0), (-9.0, 9.0),
                 (-0.01, 0.01), (1.0, 40.0)):
        assert log_normal_interval(a, b) == pytest.approx(math.log(phi(b) - phi(a)), rel=1e-6)
    for z in (10.0, 20.0, 35.0):
        tail = -0.5 * z * z - math.log(z * math.sqrt(2.0 * math.pi)) + math.log(1.0 - 1.0 / z ** 2)
        assert log_normal_interval(z, z + 50.0) == pytest.approx(tail, abs=3.0 / z ** 4)
        assert log_normal_interval(-z - 50.0, -z) == log_normal_interval(z, z + 50.0)


def test_much_stray_light_needs_a_dim_lamp():
    """Stray light s relative to the lit card caps the lamp at STRAY_MAX / s:
    the ceilings fall as s grows and never pass the tolerated range."""
    import math
    from shared.color.default_classifier import (LIGHT_GAIN_HIGH, LIGHT_GAIN_LOW, STRAY_MAX,
                                                 stray_poses)
    poses = stray_poses()
    assert poses[0][0] == 0.0 and poses[0][2] == pytest.approx(math.log2(LIGHT_GAIN_HIGH))
    for (s0, _, top0), (s1, _, top1) in zip(poses, poses[1:]):
        assert s1 > s0 and top1 <= top0
        assert 2 ** top1 == pytest.approx(min(LIGHT_GAIN_HIGH, STRAY_MAX / s1))
        assert 2 ** top1 > LIGHT_GAIN_LOW
    (only,) = stray_poses(0.0)
    assert only[:2] == (0.0, 1.0) and only[2] == pytest.approx(math.log2(LIGHT_GAIN_HIGH))
