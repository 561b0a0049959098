"""The exact centroid of a uniform triangular partition, in closed form and in
integers cheap enough for an AVR (the Uno's fuzzy path; docs/fuzzy.md).

Which systems: two inputs and any number of outputs; every variable's sets are
N triangles (2 <= N <= MAX_SETS) one step h apart, of half-width h, with peaks
at low, low + h, ..., high (the end sets' outer feet lie outside the range, as
MATLAB's default partition has); exactly one AND rule of weight 1 for each
pair (E set, EC set), naming a set of every output. Anything else raises
NotUniformError, a ConfigError that names the system and what breaks it.

Why it is cheap: an input lies in one cell between two peaks, so only 2 x 2
rules fire, with strengths min(1-a, 1-b), min(1-a, b), min(a, 1-b), min(a, b).
Only neighbouring output sets overlap, so with y = (x - low) / h and
c = (N - 1) / 2 the clipped aggregate's area and moment about c are sums of
    interior set k at strength w:   area 2w - w^2,  moment (k - c) * area
    end set (half inside the range): area w - w^2/2, moment (k - c) * area
                                     -+ (w/2 - w^2/2 + w^3/6)  (- for the right end)
    each overlap of sets k, k+1:     area -(m - m^2) with m = min(w_k, w_k+1, 1/2),
                                     moment (k + 1/2 - c) * its area
and the centroid is moment / area: no crossing points, no segment loop.

Integer formats (C types of the firmware port in brackets):
    positions   y_q12 on [0, (N-1) * 4096]; cell = y >> 12, a = y & 4095  [int16]
    strengths   w_q12 in [0, 4096]                                        [uint16]
    areas       Q13 units of h (1.0 = 8192); the total is in [3072, 26624] [int16]
    moment      m2: Q13 area times half-steps, 2 * (k - c) being an integer [int32]
    output      the centroid's offset from the range's midpoint, Q12 of h:
                |offset_q12| <= c * 4096                                  [int16]
The one division is a multiplication by a reciprocal: the area is brought to
[2**14, 2**15) by at most two constant shifts (applied to the moment too), and
2**28 / area is read from RECIP_Q28 (65 knots, linear interpolation). Every
intermediate stays within +-2**30.
"""
from shared.errors import ConfigError
from shared.fixed import saturate, shr_round

MAX_SETS = 15
ONE_Q12 = 1 << 12
HALF_Q12 = 1 << 11
FRACTION_MASK = ONE_Q12 - 1
RECIP_KNOTS = 65
# RECIP_Q28[j] = round(2**28 / (16384 + 256 * j)): 16384 down to 8192.
RECIP_Q28 = tuple((2 * (1 << 28) // (16384 + 256 * j) + 1) // 2 for j in range(RECIP_KNOTS))
THIRD_Q16 = 21846            # x / 3 as (x * 21846 + 2**15) >> 16, exact enough for x <= 4096
# The smallest total area: some rule fires at >= 1/2, and an end set's half at
# 1/2 has area 3/8 (3072 in Q13); the largest is 1 + 3 * 3/4 units (26624).
AREA_MIN_Q13 = 3072
AREA_MAX_Q13 = 26624


class NotUniformError(ConfigError):
    """The system is not a uniform triangular partition with a full rule grid,
    so the closed-form centroid does not apply (use the general FixedEngine)."""


def _refuse(system, why):
    raise NotUniformError(f"fuzzy system '{system.name}' is not a uniform triangular "
                          f"partition with one AND rule per input pair, so the Uno's "
                          f"closed-form centroid refuses it: {why}")


def partition_step(system, var):
    """(N, h) of a uniform partition of `var`, or NotUniformError."""
    n = len(var.terms)
    if not 2 <= n <= MAX_SETS:
        _refuse(system, f"variable '{var.name}' has {n} sets (2 to {MAX_SETS} are supported)")
    h = (var.high - var.low) / (n - 1)
    tolerance = 1e-9 * h
    for k, term in enumerate(var.terms):
        peak = var.low + k * h
        if term.b != term.c:
            _refuse(system, f"set '{term.name}' of '{var.name}' has a plateau "
                            f"({term.shape} {term.params})")
        if (abs(term.b - peak) > tolerance or abs(term.a - (peak - h)) > tolerance
                or abs(term.d - (peak + h)) > tolerance):
            _refuse(system, f"set '{term.name}' of '{var.name}' is {term.shape} "
                            f"{term.params}, not the triangle [{peak - h:g} {peak:g} "
                            f"{peak + h:g}] of a uniform partition")
    return n, h


class UniformCentroid:
    """Closed-form integer centroids for a uniform system (see the module doc).

    evaluate_q12(ye_q12, yec_q12, offsets_q12) writes, for each output, the
    centroid's offset from the midpoint of its range in Q12 of that output's
    step h; it allocates nothing.
    """

    def __init__(self, system):
        if len(system.inputs) != 2:
            _refuse(system, f"it has {len(system.inputs)} inputs, not 2")
        if not system.outputs:
            _refuse(system, "it has no outputs")
        self.system = system
        self.input_sets = []
        self.input_steps = []
        for var in system.inputs:
            n, h = partition_step(system, var)
            self.input_sets.append(n)
            self.input_steps.append(h)
        self.output_sets = []
        self.output_steps = []
        for var in system.outputs:
            n, h = partition_step(system, var)
            self.output_sets.append(n)
            self.output_steps.append(h)
        n_e, n_ec = self.input_sets
        # consequents[j][i * n_ec + m]: 0-based set of output j for the rule (i, m)
        self.consequents = [[-1] * (n_e * n_ec) for _ in system.outputs]
        for number, rule in enumerate(system.rules, 1):
            if rule.connective != "and" or rule.weight != 1.0:
                _refuse(system, f"rule {number} is not an AND rule of weight 1")
            first, second = rule.antecedent
            if first <= 0 or second <= 0:
                _refuse(system, f"rule {number} has a NOT or a don't-care antecedent")
            cell = (first - 1) * n_ec + (second - 1)
            for j, c in enumerate(rule.consequent):
                if c <= 0:
                    _refuse(system, f"rule {number} names no set of output "
                                    f"'{system.outputs[j].name}'")
                if self.consequents[j][cell] >= 0:
                    _refuse(system, f"rule {number} repeats the pair "
                                    f"({system.inputs[0].terms[first - 1].name}, "
                                    f"{system.inputs[1].terms[second - 1].name})")
                self.consequents[j][cell] = c - 1
        for cell in range(n_e * n_ec):
            if self.consequents[0][cell] < 0:
                _refuse(system, f"no rule for the pair "
                                f"({system.inputs[0].terms[cell // n_ec].name}, "
                                f"{system.inputs[1].terms[cell % n_ec].name})")
        self.position_max_q12 = [(n - 1) * ONE_Q12 for n in self.input_sets]
        # Scratch, so that a step allocates nothing.
        self._strengths = [0, 0, 0, 0]
        self._cells = [0, 0, 0, 0]
        self._w = [[0] * n for n in self.output_sets]

    def evaluate_q12(self, ye_q12, yec_q12, offsets_q12):
        """Inputs as positions in Q12 steps from each input's low end (clamped
        here to [0, (N-1) * 4096]); outputs written into offsets_q12."""
        ye_q12 = saturate(ye_q12, 0, self.position_max_q12[0])
        yec_q12 = saturate(yec_q12, 0, self.position_max_q12[1])
        n_ec = self.input_sets[1]
        i = ye_q12 >> 12
        a = ye_q12 & FRACTION_MASK
        if i == self.input_sets[0] - 1:     # the top end: the last cell at a = 1
            i -= 1
            a = ONE_Q12
        m = yec_q12 >> 12
        b = yec_q12 & FRACTION_MASK
        if m == n_ec - 1:
            m -= 1
            b = ONE_Q12
        na = ONE_Q12 - a
        nb = ONE_Q12 - b
        s = self._strengths
        s[0] = na if na < nb else nb
        s[1] = na if na < b else b
        s[2] = a if a < nb else nb
        s[3] = a if a < b else b
        cells = self._cells
        cells[0] = i * n_ec + m
        cells[1] = cells[0] + 1
        cells[2] = cells[0] + n_ec
        cells[3] = cells[2] + 1
        for j in range(len(offsets_q12)):
            offsets_q12[j] = _centroid(self.consequents[j], cells, s, self._w[j],
                                       self.output_sets[j])

    def output_value(self, j, offset_q12):
        """The offset of output j as a float in its own units (tests, docs)."""
        var = self.system.outputs[j]
        return (var.low + var.high) / 2 + self.output_steps[j] * offset_q12 / ONE_Q12


def _square_q12(w):
    return (w * w + HALF_Q12) >> 12


def _centroid(consequents, cells, s, w, n):
    """One output: aggregate the 4 rules into w (max per set), then the closed form."""
    for r in range(4):
        k = consequents[cells[r]]
        if s[r] > w[k]:
            w[k] = s[r]
    area = 0
    moment = 0                      # Q13 area times half-steps from the centre
    last = n - 1
    previous = 0
    for k in range(n):
        wk = w[k]
        if wk > 0:
            w[k] = 0                # leave the scratch clean for the next step
            square = _square_q12(wk)
            position = 2 * k - last            # 2 * (k - c)
            if k == 0 or k == last:
                part = 2 * wk - square          # half a clipped triangle
                # its moment about its own peak: w/2 - w^2/2 + w^3/6, times 2 half-steps
                cube = (square * wk + HALF_Q12) >> 12
                tip = 2 * (wk - square + ((cube * THIRD_Q16 + 32768) >> 16))
                moment += position * part + (tip if k == 0 else -tip)
            else:
                part = 4 * wk - 2 * square      # a whole clipped triangle
                moment += position * part
            area += part
            if previous > 0:
                low = previous if previous < wk else wk
                if low > HALF_Q12:
                    low = HALF_Q12
                overlap = 2 * low - 2 * _square_q12(low)
                area -= overlap
                moment -= (position - 1) * overlap   # 2 * (k - 1/2 - c)
        previous = wk
    return _divide(moment, area)


def _divide(moment, area):
    """2048 * moment / area (the offset in Q12 steps), by the reciprocal table."""
    if area < 8192:                 # area >= AREA_MIN_Q13 = 3072
        area <<= 2
        moment <<= 2
    if area < 16384:
        area <<= 1
        moment <<= 1
    # area in [2**14, 2**15): index and fraction of the reciprocal's knots
    index = (area - 16384) >> 8
    fraction = area & 255
    upper = RECIP_Q28[index]
    reciprocal = upper - (((upper - RECIP_Q28[index + 1]) * fraction + 128) >> 8)
    return shr_round(shr_round(moment, 3) * reciprocal, 14)
