"""The float inference of system.py, compiled to integers.

Positions are _u: each variable's range [low, high] maps onto [0, SPAN_U]
(4096), so one rounding rule serves every universe. Grades and strengths are
_q15 (1.0 == 32768). The exact centroid integrates the aggregate between
every kink with these bounds (see shared/fixed.py for the +-2**30 rule):
    segment area  dx * (ya + yb)            <= 2**12 * 2**16 = 2**28
    summed area   shr_round(area, 11)       <= 2**17 over the whole range
    moment        area_r * centroid_u       <= 2**17 * 2**12 = 2**29
The discrete centroid sums mu * index over at most MAX_DISCRETE_POINTS (128)
points: sum(mu * i) < 128 * 2**15 * 127 < 2**29, and the remainder of
sum(mu * i) / sum(mu), shifted left by 8 for the fraction, stays below
sum(mu) * 2**8 <= 128 * 2**15 * 2**8 = 2**30.

evaluate_u() allocates nothing: every buffer is made in the constructor, and
the loops use range() and plain ints only, so it runs on MicroPython without
touching the heap and ports line for line to C++ with int32_t.
"""
import math

from shared.fixed import ONE_Q15, SPAN_U, div_round, shr_round, to_fixed
from shared.fuzzy.system import DEFUZZ_DISCRETE, DEFUZZ_EXACT, DEFAULT_POINTS
from shared.fuzzy.terms import FuzzyError

MAX_DISCRETE_POINTS = 128
AREA_SHIFT = 11
# Breakpoints may lie outside the range (MATLAB's end sets do), but within
# +-BREAKPOINT_LIMIT_U, so that (u - a) << 15 in grade_q15 stays below 2**30.
BREAKPOINT_LIMIT_U = 1 << 14


def value_to_u(var, x):
    """A value in universe units to a clamped _u position (configuration/boundary use)."""
    if not math.isfinite(x):
        raise FuzzyError(f"'{var.name}' must be a finite number, got {x}")
    return to_fixed((var.clip(x) - var.low) / (var.high - var.low), 12)


def u_to_value(var, u):
    return var.low + u * (var.high - var.low) / SPAN_U


def _where(thing):
    """'file.fis:12: ' for a variable or set read from a .fis file, else ''."""
    where = getattr(thing, "where", None)
    return where + ": " if where else ""


def _term_u(var, term):
    span = var.high - var.low
    limit = BREAKPOINT_LIMIT_U / SPAN_U
    # Checked as floats first: a set at -1e308, or a range 5e-324 wide, would
    # overflow the conversion to an int.
    for p in (term.a, term.b, term.c, term.d):
        position = (p - var.low) / span
        if not -limit <= position <= limit:
            raise FuzzyError(f"{_where(term)}set '{term.name}' of '{var.name}' reaches "
                             f"{term.params} far outside the range [{var.low}, {var.high}]: the "
                             f"fixed-point path holds sets within 3 range-widths of it (trim the "
                             f"set, or widen a range this narrow; the float path is fine)")
    points_u = [to_fixed((p - var.low) / span, 12) for p in (term.a, term.b, term.c, term.d)]
    for p in points_u:
        if not -BREAKPOINT_LIMIT_U <= p <= BREAKPOINT_LIMIT_U:
            raise FuzzyError(f"{_where(term)}set '{term.name}' of '{var.name}' reaches "
                             f"{term.params} far outside the range [{var.low}, {var.high}]: the "
                             f"fixed-point path holds sets within 3 range-widths of it (trim the "
                             f"set; the float path is fine)")
    return points_u


def grade_q15(a, b, c, d, u):
    if u < a or u > d:
        return 0
    if u < b:
        return div_round((u - a) << 15, b - a)
    if u <= c:
        return ONE_Q15
    return div_round((d - u) << 15, d - c)


class FixedEngine:
    def __init__(self, system, defuzz=DEFUZZ_EXACT, points=DEFAULT_POINTS):
        if defuzz not in (DEFUZZ_EXACT, DEFUZZ_DISCRETE):
            raise FuzzyError(f"unknown defuzzifier '{defuzz}' (use exact or discrete)")
        if defuzz == DEFUZZ_DISCRETE and not 2 <= points <= MAX_DISCRETE_POINTS:
            raise FuzzyError(f"the fixed-point discrete centroid takes 2..{MAX_DISCRETE_POINTS} "
                             f"points, got {points}")
        self.system = system
        self.exact = defuzz == DEFUZZ_EXACT
        self.points = points
        self.n_inputs = len(system.inputs)
        self.n_outputs = len(system.outputs)
        # terms_u[var][k] = [a, b, c, d] in _u, inputs then outputs
        self.in_terms_u = [[_term_u(v, t) for t in v.terms] for v in system.inputs]
        self.out_terms_u = [[_term_u(v, t) for t in v.terms] for v in system.outputs]
        self.out_default_u = [value_to_u(v, v.default) for v in system.outputs]
        self.out_intervals_u = []
        for v in system.outputs:
            intervals = []
            for x0, x1, live in v.intervals:
                u0 = value_to_u(v, x0)
                u1 = value_to_u(v, x1)
                if u1 > u0:
                    intervals.append((u0, u1, list(live)))
            self.out_intervals_u.append(intervals)
        self.rule_antecedent = [r.antecedent for r in system.rules]
        self.rule_consequent = [r.consequent for r in system.rules]
        self.rule_weight_q15 = [to_fixed(r.weight, 15) for r in system.rules]
        self.rule_is_and = [r.connective == "and" for r in system.rules]
        self.rules_by_first_term = system.rules_by_first_term
        self.rules_by_pair = system.rules_by_pair
        self.rules_always = system.rules_always
        # Work buffers, made once.
        self.grades_q15 = [[0] * len(v.terms) for v in system.inputs]
        self.strengths_q15 = [[0] * len(v.terms) for v in system.outputs]
        # Candidates per interval: a clip point per live set and three crossings
        # per pair of live sets.
        most_live = max([len(live) for intervals in self.out_intervals_u
                         for _u0, _u1, live in intervals] or [1])
        self.xs_u = [0] * (most_live + 3 * most_live * (most_live - 1) // 2)
        most_terms = max(len(v.terms) for v in system.outputs)
        self.line_w = [0] * most_terms
        self.line_term = [0] * most_terms
        self.line_g0 = [0] * most_terms
        self.line_g1 = [0] * most_terms
        self.points_u = [div_round(i * SPAN_U, points - 1) for i in range(points)] \
            if defuzz == DEFUZZ_DISCRETE else []

    # -- inference -------------------------------------------------------------
    def evaluate_u(self, inputs_u, outputs_u):
        """Fills outputs_u (a list of n_outputs ints) from inputs_u (clamped _u ints)."""
        self._fire(inputs_u)
        for j in range(self.n_outputs):
            if self.exact:
                outputs_u[j] = self._exact_centroid_u(j)
            else:
                outputs_u[j] = self._discrete_centroid_u(j)

    def _fire(self, inputs_u):
        for i in range(self.n_inputs):
            terms = self.in_terms_u[i]
            grades = self.grades_q15[i]
            u = inputs_u[i]
            for k in range(len(terms)):
                t = terms[k]
                grades[k] = grade_q15(t[0], t[1], t[2], t[3], u)
        for j in range(self.n_outputs):
            strengths = self.strengths_q15[j]
            for k in range(len(strengths)):
                strengths[k] = 0
        first = self.grades_q15[0]
        second = self.grades_q15[1] if self.n_inputs > 1 else first
        n_second = len(second) if self.n_inputs > 1 else 0
        for k in range(len(first)):
            if first[k] > 0:
                filed = self.rules_by_first_term[k]
                for n in range(len(filed)):
                    self._apply(filed[n])
                row = self.rules_by_pair[k]
                for m in range(n_second):
                    if second[m] > 0:
                        filed = row[m]
                        for n in range(len(filed)):
                            self._apply(filed[n])
        always = self.rules_always
        for n in range(len(always)):
            self._apply(always[n])

    def _apply(self, r):
        antecedent = self.rule_antecedent[r]
        is_and = self.rule_is_and[r]
        level = ONE_Q15 if is_and else 0
        for i in range(self.n_inputs):
            a = antecedent[i]
            if a == 0:
                continue
            if a > 0:
                g = self.grades_q15[i][a - 1]
            else:
                g = ONE_Q15 - self.grades_q15[i][-a - 1]
            if is_and:
                if g < level:
                    level = g
            elif g > level:
                level = g
        weight = self.rule_weight_q15[r]
        if weight != ONE_Q15:
            level = shr_round(level * weight, 15)
        if level <= 0:
            return
        consequent = self.rule_consequent[r]
        for j in range(self.n_outputs):
            c = consequent[j]
            if c > 0:
                strengths = self.strengths_q15[j]
                if level > strengths[c - 1]:
                    strengths[c - 1] = level

    def _envelope_q15(self, terms, n_lines, u):
        """The aggregate at u: the max over the live lines of min(grade, strength)."""
        best = 0
        for n in range(n_lines):
            t = terms[self.line_term[n]]
            g = grade_q15(t[0], t[1], t[2], t[3], u)
            w = self.line_w[n]
            if g > w:
                g = w
            if g > best:
                best = g
        return best

    def _add_candidate(self, count, u, u0, u1):
        # Insertion into the sorted candidate buffer, dropping duplicates.
        if u <= u0 or u >= u1:
            return count
        xs = self.xs_u
        i = count
        while i > 0 and xs[i - 1] > u:
            xs[i] = xs[i - 1]
            i -= 1
        if i > 0 and xs[i - 1] == u:
            while i < count:
                xs[i] = xs[i + 1]
                i += 1
            return count
        xs[i] = u
        return count + 1

    def _exact_centroid_u(self, j):
        strengths = self.strengths_q15[j]
        terms = self.out_terms_u[j]
        intervals = self.out_intervals_u[j]
        area_sum = 0
        moment_sum = 0
        for n in range(len(intervals)):
            interval = intervals[n]
            u0 = interval[0]
            u1 = interval[1]
            live = interval[2]
            n_lines = 0
            for m in range(len(live)):
                k = live[m]
                w = strengths[k]
                if w > 0:
                    t = terms[k]
                    self.line_term[n_lines] = k
                    self.line_w[n_lines] = w
                    self.line_g0[n_lines] = grade_q15(t[0], t[1], t[2], t[3], u0)
                    self.line_g1[n_lines] = grade_q15(t[0], t[1], t[2], t[3], u1)
                    n_lines += 1
            if n_lines == 0:
                continue
            du = u1 - u0
            count = 0
            for a in range(n_lines):
                ga = self.line_g0[a]
                sa = self.line_g1[a] - ga
                if sa != 0:
                    count = self._add_candidate(
                        count, u0 + div_round((self.line_w[a] - ga) * du, sa), u0, u1)
                for b in range(a + 1, n_lines):
                    gb = self.line_g0[b]
                    sb = self.line_g1[b] - gb
                    if sa != sb:
                        count = self._add_candidate(
                            count, u0 + div_round((gb - ga) * du, sa - sb), u0, u1)
                    if sa != 0:
                        count = self._add_candidate(
                            count, u0 + div_round((self.line_w[b] - ga) * du, sa), u0, u1)
                    if sb != 0:
                        count = self._add_candidate(
                            count, u0 + div_round((self.line_w[a] - gb) * du, sb), u0, u1)
            ua = u0
            ya = self._envelope_q15(terms, n_lines, u0)
            for c in range(count + 1):
                ub = self.xs_u[c] if c < count else u1
                yb = self._envelope_q15(terms, n_lines, ub)
                dx = ub - ua
                height = ya + yb
                if height > 0:
                    area_r = shr_round(dx * height, AREA_SHIFT)
                    centre_u = ua + div_round(dx * (ya + 2 * yb), 3 * height)
                    area_sum += area_r
                    moment_sum += area_r * centre_u
                ua = ub
                ya = yb
        if area_sum <= 0:
            return self.out_default_u[j]
        return div_round(moment_sum, area_sum)

    def _discrete_centroid_u(self, j):
        strengths = self.strengths_q15[j]
        terms = self.out_terms_u[j]
        n_lines = 0
        for k in range(len(strengths)):
            if strengths[k] > 0:
                self.line_term[n_lines] = k
                self.line_w[n_lines] = strengths[k]
                n_lines += 1
        weighted = 0
        total = 0
        for i in range(self.points):
            mu = self._envelope_q15(terms, n_lines, self.points_u[i])
            weighted += mu * i
            total += mu
        if total == 0:
            return self.out_default_u[j]
        # index = weighted / total, kept to 1/256 of a point; then to _u.
        whole = weighted // total
        frac_256 = div_round((weighted - whole * total) << 8, total)
        return div_round(((whole << 8) + frac_256) * (SPAN_U >> 8), self.points - 1)

    # -- boundary helpers (floats: not for a control step) ----------------------
    def evaluate(self, values):
        inputs_u = [value_to_u(v, x) for v, x in zip(self.system.inputs, values)]
        outputs_u = [0] * self.n_outputs
        self.evaluate_u(inputs_u, outputs_u)
        return [u_to_value(v, u) for v, u in zip(self.system.outputs, outputs_u)]
