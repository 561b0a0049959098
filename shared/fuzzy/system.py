"""A Mamdani fuzzy system and its float inference.

MATLAB's defaults throughout: AND = min, OR = max, implication = min,
aggregation = max, defuzzification = centroid. Two centroids are offered:
    "exact"     the centroid of the piecewise-linear aggregate, integrated
                segment by segment between every kink (no sampling error);
    "discrete"  MATLAB's N-point centroid sum(mu*x)/sum(mu) over N evenly
                spaced points of the output range (N = 101 as in evalfis).
When no rule fires for an output, the result is that output's default: the
midpoint of its range (MATLAB's answer) unless one is configured.

Rules use MATLAB's .fis encoding so that a rule line maps one to one:
antecedent[i] is the 1-based term of input i, 0 for "don't care" and -k for
"NOT term k"; consequent[j] is the 1-based term of output j or 0 for none.
"""
import math

from shared.fuzzy.terms import VALUE_LIMIT, FuzzyError

DEFUZZ_EXACT = "exact"
DEFUZZ_DISCRETE = "discrete"
DEFAULT_POINTS = 101


class Variable:
    def __init__(self, name, low, high, terms, default=None):
        if not (math.isfinite(low) and math.isfinite(high) and math.isfinite(high - low)):
            raise FuzzyError(f"variable '{name}': range [{low}, {high}] must be finite")
        if not low < high:
            raise FuzzyError(f"variable '{name}': range [{low}, {high}] is empty")
        if not (-VALUE_LIMIT <= low and high <= VALUE_LIMIT):
            raise FuzzyError(f"variable '{name}': range [{low}, {high}] must lie within "
                             f"+-{VALUE_LIMIT:g} (beyond it the centroid overflows)")
        if default is not None and not (math.isfinite(default) and low <= default <= high):
            raise FuzzyError(f"variable '{name}': the default {default} must lie in "
                             f"[{low}, {high}]")
        if not terms:
            raise FuzzyError(f"variable '{name}' has no membership functions")
        names = [t.name for t in terms]
        for n in names:
            if names.count(n) > 1:
                raise FuzzyError(f"variable '{name}' has two sets named '{n}'")
        self.name = name
        self.low = float(low)
        self.high = float(high)
        self.terms = list(terms)
        self.default = (self.low + self.high) / 2 if default is None else float(default)
        self._prepare_intervals()

    def clip(self, x):
        return self.low if x < self.low else self.high if x > self.high else x

    def _prepare_intervals(self):
        # Between consecutive breakpoints of all sets, each set is linear (or zero):
        # the exact centroid integrates the aggregate interval by interval.
        points = {self.low, self.high}
        for t in self.terms:
            for p in (t.a, t.b, t.c, t.d):
                if self.low < p < self.high:
                    points.add(p)
        points = sorted(points)
        self.intervals = []
        for x0, x1 in zip(points, points[1:]):
            mid = (x0 + x1) / 2
            live = [k for k, t in enumerate(self.terms) if t.a < mid < t.d]
            if live:
                self.intervals.append((x0, x1, live))


class Rule:
    def __init__(self, antecedent, consequent, weight=1.0, connective="and"):
        if connective not in ("and", "or"):
            raise FuzzyError(f"rule connective must be 'and' or 'or', got {connective!r}")
        if not 0.0 <= weight <= 1.0:
            raise FuzzyError(f"rule weight must lie in [0, 1], got {weight}")
        self.antecedent = [int(a) for a in antecedent]
        self.consequent = [int(c) for c in consequent]
        self.weight = float(weight)
        self.connective = connective


class FuzzySystem:
    def __init__(self, name, inputs, outputs, rules):
        self.name = name
        self.inputs = list(inputs)
        self.outputs = list(outputs)
        self.rules = []
        for number, rule in enumerate(rules, 1):
            self._check_rule(number, rule)
            self.rules.append(rule)
        self._index_rules()

    # -- construction ---------------------------------------------------------
    def _check_rule(self, number, rule):
        try:
            check_rule(rule, self.inputs, self.outputs)
        except FuzzyError as error:
            raise FuzzyError(f"rule {number}: {error}")

    def _index_rules(self):
        # Only rules that can fire are evaluated. An AND rule fires only when
        # every set it names is active, so a rule naming sets of the first two
        # inputs is filed under that pair, and one naming a set of the first
        # input only under that set; OR rules, and rules that start with NOT or
        # "don't care", are always checked.
        second_terms = self.inputs[1].terms if len(self.inputs) > 1 else []
        self.rules_by_pair = [[[] for _ in second_terms] for _ in self.inputs[0].terms]
        self.rules_by_first_term = [[] for _ in self.inputs[0].terms]
        self.rules_always = []
        for i, rule in enumerate(self.rules):
            first = rule.antecedent[0]
            second = rule.antecedent[1] if len(rule.antecedent) > 1 else 0
            if rule.connective != "and" or first <= 0:
                self.rules_always.append(i)
            elif second > 0:
                self.rules_by_pair[first - 1][second - 1].append(i)
            else:
                self.rules_by_first_term[first - 1].append(i)

    # -- inference --------------------------------------------------------------
    def fire(self, values):
        """Aggregated strength of every output set: strengths[j][k] for output j, set k."""
        if len(values) != len(self.inputs):
            raise FuzzyError(f"system '{self.name}' takes {len(self.inputs)} inputs, "
                             f"got {len(values)}")
        grades = []
        for var, x in zip(self.inputs, values):
            if not math.isfinite(x):
                raise FuzzyError(f"input '{var.name}' must be a finite number, got {x}")
            x = var.clip(x)
            grades.append([t.grade(x) for t in var.terms])
        strengths = [[0.0] * len(v.terms) for v in self.outputs]
        second_grades = grades[1] if len(grades) > 1 else []
        for k, g in enumerate(grades[0]):
            if g > 0.0:
                for r in self.rules_by_first_term[k]:
                    self._apply(self.rules[r], grades, strengths)
                row = self.rules_by_pair[k]
                for m, g2 in enumerate(second_grades):
                    if g2 > 0.0:
                        for r in row[m]:
                            self._apply(self.rules[r], grades, strengths)
        for r in self.rules_always:
            self._apply(self.rules[r], grades, strengths)
        return strengths

    @staticmethod
    def _apply(rule, grades, strengths):
        is_and = rule.connective == "and"
        level = 1.0 if is_and else 0.0
        for i, a in enumerate(rule.antecedent):
            if a == 0:
                continue
            g = grades[i][a - 1] if a > 0 else 1.0 - grades[i][-a - 1]
            if is_and:
                if g < level:
                    level = g
            elif g > level:
                level = g
        level *= rule.weight
        if level <= 0.0:
            return
        for j, c in enumerate(rule.consequent):
            if c > 0 and level > strengths[j][c - 1]:
                strengths[j][c - 1] = level

    def evaluate(self, values, defuzz=DEFUZZ_EXACT, points=DEFAULT_POINTS):
        """Crisp outputs (a list, in output order) for crisp inputs (in input order)."""
        strengths = self.fire(values)
        if defuzz == DEFUZZ_EXACT:
            return [exact_centroid(v, s) for v, s in zip(self.outputs, strengths)]
        if defuzz == DEFUZZ_DISCRETE:
            if points < 2:
                raise FuzzyError(f"the discrete centroid needs at least 2 points, got {points}")
            return [discrete_centroid(v, s, points) for v, s in zip(self.outputs, strengths)]
        raise FuzzyError(f"unknown defuzzifier '{defuzz}' (use exact or discrete)")



def check_rule(rule, inputs, outputs):
    """Raises FuzzyError if the rule does not fit these variables."""
    if len(rule.antecedent) != len(inputs) or len(rule.consequent) != len(outputs):
        raise FuzzyError(f"{len(rule.antecedent)} antecedents and {len(rule.consequent)} "
                         f"consequents for a system of {len(inputs)} inputs and "
                         f"{len(outputs)} outputs")
    for var, index in zip(inputs, rule.antecedent):
        if abs(index) > len(var.terms):
            raise FuzzyError(f"input '{var.name}' has no set {abs(index)} "
                             f"(it has {len(var.terms)})")
    for var, index in zip(outputs, rule.consequent):
        if index < 0:
            raise FuzzyError("NOT in a consequent is not supported")
        if index > len(var.terms):
            raise FuzzyError(f"output '{var.name}' has no set {index} "
                             f"(it has {len(var.terms)})")
    if all(a == 0 for a in rule.antecedent):
        raise FuzzyError("the rule has no antecedent")


def aggregate(var, strengths, x):
    """The aggregated output membership at x: max over sets of min(strength, grade)."""
    best = 0.0
    for w, term in zip(strengths, var.terms):
        if w > best:
            g = term.grade(x)
            m = w if w < g else g
            if m > best:
                best = m
    return best


def discrete_centroid(var, strengths, points=DEFAULT_POINTS):
    num = 0.0
    den = 0.0
    step = (var.high - var.low) / (points - 1)
    for i in range(points):
        x = var.low + i * step
        mu = aggregate(var, strengths, x)
        num += mu * x
        den += mu
    return num / den if den > 0.0 else var.default


def exact_centroid(var, strengths):
    """Centroid of the piecewise-linear aggregate, integrated exactly.

    Inside one interval of `var.intervals` every live set is a line, so each
    clipped set is min(w, line) and the aggregate is their maximum. It is
    linear between the interval ends, the clip points and the pairwise
    crossings; integrating trapezoids between those points is exact.
    """
    area = 0.0
    moment = 0.0
    for x0, x1, live in var.intervals:
        lines = []
        for k in live:
            w = strengths[k]
            if w > 0.0:
                term = var.terms[k]
                # A vertical edge at an interval end belongs to the set's side,
                # so grade() at both ends is already the limit from inside.
                g0 = term.grade(x0)
                g1 = term.grade(x1)
                lines.append((w, g0, (g1 - g0) / (x1 - x0)))
        if not lines:
            continue
        xs = [x0, x1]
        for i, (wi, gi, si) in enumerate(lines):
            if si != 0.0:
                _add_inside(xs, x0 + (wi - gi) / si, x0, x1)
            for wj, gj, sj in lines[i + 1:]:
                if si != sj:
                    _add_inside(xs, x0 + (gj - gi) / (si - sj), x0, x1)
                if si != 0.0:
                    _add_inside(xs, x0 + (wj - gi) / si, x0, x1)
                if sj != 0.0:
                    _add_inside(xs, x0 + (wi - gj) / sj, x0, x1)
        xs.sort()
        xa = xs[0]
        ya = _envelope(lines, xa - x0)
        for xb in xs[1:]:
            yb = _envelope(lines, xb - x0)
            dx = xb - xa
            if dx > 0.0:
                area += dx * (ya + yb)
                moment += dx * (ya * (2 * xa + xb) + yb * (xa + 2 * xb)) / 3
            xa = xb
            ya = yb
    return moment / area if area > 0.0 else var.default


def _add_inside(xs, x, x0, x1):
    if x0 < x < x1:
        xs.append(x)


def _envelope(lines, t):
    best = 0.0
    for w, g, s in lines:
        m = g + s * t
        if m > w:
            m = w
        if m > best:
            best = m
    return best
