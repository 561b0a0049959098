#!/usr/bin/env python3
"""Generates two firmware headers from shared/ (never edit them by hand):
  firmware_arduino/alex/src/pid_uno_formats.h: the Uno PID's fixed binary
      points, term shifts and limits (shared/pid_uno.py);
  firmware_arduino/alex/src/fuzzy_pid_uno_tables.h: the seed system's uniform
      partition, its per-cell rule plans, the reciprocal table and the fuzzy
      layer's formats (shared/fuzzy/uniform.py, shared/fuzzy_pid_uno.py).

In each cell the rules are numbered r = 0: (i, m), 1: (i, m+1), 2: (i+1, m),
3: (i+1, m+1); their 4 strengths take only 3 values, X = min(hi_a, hi_b),
lo_a and lo_b (lo_a = min(a, 1 - a), hi_a = 1 - lo_a). The cell splits into 8
triangles in each of which the order of the strengths, and which value each
rule has, are fixed. So a plan per (cell, triangle, output) names, for each
output set that fires, the value it takes (its strongest rule's, as
shared/fuzzy/uniform.py aggregates) and the value that gives its overlap with
the set before it: no comparisons at run time.

A plan depends only on the 4 rules' sets relative to the lowest of them (the
cell's pattern) and on the triangle, so the table holds each pattern's 8
plans once, with sets counted from that lowest one, and a byte per (cell,
output) names the pattern and the lowest set (the seed's 108 (cell, output)
pairs have 28 patterns: 1,004 B where a plan per (cell, triangle, output)
took 3,456 B).

    python tools/gen_firmware_fuzzy_uno.py          # rewrite the header
    python tools/gen_firmware_fuzzy_uno.py --check  # exit 1 if it is stale
"""
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from shared.fuzzy.uniform import RECIP_Q28, UniformCentroid  # noqa: E402
from shared.fuzzy_pid_rules import build_seed_system  # noqa: E402
from shared.fuzzy_pid_uno import (INPUT_FRACTION_BITS, INPUT_Q16_MAX,  # noqa: E402
                                  INPUT_Q16_MIN, SLOPE_FRACTION_BITS, FuzzyPIDUno)
from shared.pid_uno import (ERROR_LIMIT, GAIN_FRACTION_BITS, GAIN_MAX_Q16,  # noqa: E402
                            INPUT_LIMIT, MANTISSA_LIMIT, TERM_FRACTION_BITS, TERM_LIMIT_Q16,
                            TERM_SHIFTS)
from tools.firmware_header import write_or_check  # noqa: E402

SOURCE_DIR = REPO_ROOT / "firmware_arduino" / "alex" / "src"
HEADER = SOURCE_DIR / "fuzzy_pid_uno_tables.h"
FORMATS_HEADER = SOURCE_DIR / "pid_uno_formats.h"
# k takes 3 bits of a plan entry, and the C port keeps the moment's >> 3 in
# int16, which needs (N - 1) * 4096 < 2**15.
C_MAX_SETS = 8
END_OF_PLAN = 0x01
# A cell's code byte: the pattern in 5 bits, its lowest set in 3.
MAX_PATTERNS = 32


def strengths(a, b):
    return (min(1 - a, 1 - b), min(1 - a, b), min(a, 1 - b), min(a, b))


def region(a, b):
    """The triangle of the cell that (a, b) lies in, as the C code computes it:
    bit 2 a < b, bit 1 a + b < 1, bit 0 b < 1/2 where a is the extreme
    coordinate (bits 2 and 1 agree), else a < 1/2. In each of the 8 the
    order of the 4 strengths is fixed."""
    below = a < b
    left = a + b < 1
    third = (b < 0.5) if below == left else (a < 0.5)
    return (below << 2) | (left << 1) | third


def interior_samples():
    """(a, b, region) over a 64 x 64 grid of the cell, off the triangles' edges."""
    for x in range(64):
        for y in range(64):
            a, b = (x + 0.5) / 64, (y + 0.5) / 64
            if abs(a - b) > 1e-9 and abs(a + b - 1) > 1e-9:
                yield a, b, region(a, b)


def strength_ranks():
    """ranks[region][r]: 0 for the largest strength in that region, ties by r."""
    ranks = {}
    for a, b, code in interior_samples():
        s = strengths(a, b)
        order = sorted(range(4), key=lambda r: (-s[r], r))
        rank = [0] * 4
        for position, r in enumerate(order):
            rank[r] = position
        previous = ranks.setdefault(code, rank)
        for r in range(4):
            for q in range(4):
                # one order per region: no pair swaps inside it
                if s[r] > s[q] + 1e-12:
                    assert previous[r] < previous[q], (code, a, b)
    assert sorted(ranks) == list(range(8))
    return [ranks[code] for code in range(8)]


def values(a, b):
    """The 3 values the 4 strengths take: X = min(hi_a, hi_b), lo_a, lo_b, where
    lo_a = min(a, 1 - a) and hi_a = 1 - lo_a (likewise b)."""
    lo_a = min(a, 1 - a)
    lo_b = min(b, 1 - b)
    return (min(1 - lo_a, 1 - lo_b), lo_a, lo_b)


def value_of_rule():
    """value_of[region][r]: which of the 3 values rule r's strength is there."""
    mapping = {}
    for a, b, code in interior_samples():
        s = strengths(a, b)
        v = values(a, b)
        found = []
        for r in range(4):
            matches = [i for i in range(3) if abs(s[r] - v[i]) < 1e-12]
            assert matches, (code, r)
            found.append(matches)
        if code not in mapping:
            mapping[code] = [m[0] for m in found]
        for r in range(4):
            assert mapping[code][r] in found[r], (code, r, a, b)
    return [mapping[code] for code in range(8)]


def plans(centroid):
    """PLAN[cell][region][output]: up to 4 entries (k << 5) | (v << 3) | (o << 1) | n,
    sorted by k, ended by END_OF_PLAN. v is the value (of X, lo_a, lo_b) of the
    rule whose strength is set k's (the largest of its rules in that region);
    n is 1 when set k - 1 is the entry before, and o is then the value of the
    weaker of the two rules, whose strength gives their overlap.
    END_OF_PLAN (k = 0 with n = 1) cannot be an entry."""
    ranks = strength_ranks()
    value_index = value_of_rule()
    n_e, n_ec = centroid.input_sets
    rows = []
    for i in range(n_e - 1):
        for m in range(n_ec - 1):
            cells = [i * n_ec + m, i * n_ec + m + 1, (i + 1) * n_ec + m, (i + 1) * n_ec + m + 1]
            per_region = []
            for code in range(8):
                rank = ranks[code]
                per_output = []
                for j in range(len(centroid.output_sets)):
                    ks = [centroid.consequents[j][cell] for cell in cells]
                    per_output.append(plan_of(ks, rank, value_index[code]))
                per_region.append(per_output)
            rows.append(per_region)
    return rows


def plan_of(ks, rank, value_index):
    """The plan of one output in one region: ks are the 4 rules' sets."""
    best = {}
    for r, k in enumerate(ks):
        if k not in best or rank[r] < rank[best[k]]:
            best[k] = r
    entries = []
    previous = None
    previous_k = None
    for k in sorted(best):
        r = best[k]
        weaker = r if previous is None or rank[r] >= rank[previous] else previous
        neighbour = 1 if previous_k is not None and k == previous_k + 1 else 0
        entries.append((k << 5) | (value_index[r] << 3) | (value_index[weaker] << 1) | neighbour)
        previous = r
        previous_k = k
    return entries + [END_OF_PLAN] * (4 - len(entries))


def compact_plans(centroid):
    """(patterns, cell_codes): patterns[p][region] are the 8 plans of a pattern,
    its sets counted from the lowest of its 4 rules'; cell_codes[cell][output]
    is (p << 3) | lowest. Adding lowest << 5 to an entry (never to
    END_OF_PLAN) gives PLAN's entry: plans() is checked against this."""
    ranks = strength_ranks()
    value_index = value_of_rule()
    n_e, n_ec = centroid.input_sets
    patterns = []
    index = {}
    cell_codes = []
    for i in range(n_e - 1):
        for m in range(n_ec - 1):
            cells = [i * n_ec + m, i * n_ec + m + 1, (i + 1) * n_ec + m, (i + 1) * n_ec + m + 1]
            codes = []
            for j in range(len(centroid.output_sets)):
                ks = [centroid.consequents[j][cell] for cell in cells]
                low = min(ks)
                relative = tuple(k - low for k in ks)
                if relative not in index:
                    index[relative] = len(patterns)
                    patterns.append([plan_of(relative, ranks[code], value_index[code])
                                     for code in range(8)])
                codes.append((index[relative] << 3) | low)
            cell_codes.append(codes)
    if len(patterns) > MAX_PATTERNS:
        raise SystemExit("the C port holds at most %d rule patterns per cell, this system has %d"
                         % (MAX_PATTERNS, len(patterns)))
    # the compact form gives every plan of the full table
    full = plans(centroid)
    for cell, codes in enumerate(cell_codes):
        for j, code in enumerate(codes):
            for region in range(8):
                plan = [e if e == END_OF_PLAN else e + ((code & 7) << 5)
                        for e in patterns[code >> 3][region]]
                assert plan == full[cell][region][j], (cell, j, region)
    return patterns, cell_codes


def fuzzy_formats(system, centroid):
    """The fuzzy layer's compile-time constants; the C port supports what the
    seed system is (unit steps, symmetric outputs), and refuses anything else."""
    controller = FuzzyPIDUno(-255, 255, system)
    for h in centroid.input_steps + centroid.output_steps:
        if h != 1:
            raise SystemExit("the C port assumes unit set steps (the seed's), got %g" % h)
    for var in system.outputs:
        if var.low + var.high != 0:
            raise SystemExit("the C port assumes outputs centred on 0, not %s" % var.name)
    if INPUT_FRACTION_BITS != 0:
        raise SystemExit("fuzzy_pid_uno.h takes ke and kec as whole numbers (no shift)")
    reach = set(controller.reach_steps)
    if len(reach) != 1:
        raise SystemExit("the C port assumes one reach for every gain, got %r" % (reach,))
    order = controller.order
    return [
        "// The fuzzy layer's formats (shared/fuzzy_pid_uno.py): positions are",
        "// zero + e * input_m (INPUT_FRACTION_BITS = 0: no shift); a gain is base +",
        "// round(offset * slope / 2**SLOPE_FRACTION_BITS) within base -+ REACH_STEPS * slope.",
        "static const uint8_t INPUT_FRACTION_BITS = %d;" % INPUT_FRACTION_BITS,
        "static const uint8_t SLOPE_FRACTION_BITS = %d;" % SLOPE_FRACTION_BITS,
        "static const int32_t INPUT_Q16_MIN = %d;" % INPUT_Q16_MIN,
        "static const int32_t INPUT_Q16_MAX = %d;" % INPUT_Q16_MAX,
        "static const int16_t ZERO_E_Q12 = %d;" % controller.zero_q12[0],
        "static const int16_t ZERO_EC_Q12 = %d;" % controller.zero_q12[1],
        "static const int16_t REACH_STEPS = %d;" % reach.pop(),
        "static const uint8_t OUT_KP = %d;   // which output is dKp, dKi, dKd" % order[0],
        "static const uint8_t OUT_KI = %d;" % order[1],
        "static const uint8_t OUT_KD = %d;" % order[2],
    ]


def render_formats():
    lines = [
        "// Generated by tools/gen_firmware_fuzzy_uno.py from shared/pid_uno.py -- do not edit.",
        "// The Uno PID's fixed binary points: a gain is mantissa / 2**bits, and a",
        "// term is mantissa * signal >> TERM_SHIFT (Q16; negative: a left shift).",
        "#ifndef ALEX_PID_UNO_FORMATS_H",
        "#define ALEX_PID_UNO_FORMATS_H",
        "#include <stdint.h>",
        "",
        "namespace alex_uno {",
        "",
        "static const int32_t INPUT_LIMIT = %d;" % INPUT_LIMIT,
        "static const int16_t ERROR_LIMIT = %d;" % ERROR_LIMIT,
        "static const int16_t MANTISSA_LIMIT = %d;" % MANTISSA_LIMIT,
        "static const uint8_t TERM_FRACTION_BITS = %d;" % TERM_FRACTION_BITS,
        "static const int32_t TERM_LIMIT_Q16 = %d;" % TERM_LIMIT_Q16,
    ]
    for g, tag in enumerate(("KP", "KI", "KD")):
        lines.append("static const uint8_t %s_FRACTION_BITS = %d;" % (tag, GAIN_FRACTION_BITS[g]))
        lines.append("static const int8_t TERM_SHIFT_%s = %d;" % (tag, TERM_SHIFTS[g]))
        lines.append("static const int32_t GAIN_MAX_Q16_%s = %d;" % (tag, GAIN_MAX_Q16[g]))
    lines += ["", "}  // namespace alex_uno", "#endif"]
    return "\n".join(lines) + "\n"


def render():
    system = build_seed_system()
    centroid = UniformCentroid(system)
    for n in centroid.input_sets + centroid.output_sets:
        if n > C_MAX_SETS:
            raise SystemExit("the C port supports at most %d sets per variable" % C_MAX_SETS)
    n_e, n_ec = centroid.input_sets
    lines = [
        "// Generated by tools/gen_firmware_fuzzy_uno.py from shared/ -- do not edit.",
        "// The seed system (shared/fuzzy_pid_rules.py) on the Uno's closed-form path",
        "// (shared/fuzzy/uniform.py) and the fuzzy layer's formats (shared/fuzzy_pid_uno.py).",
        "#ifndef ALEX_FUZZY_PID_UNO_TABLES_H",
        "#define ALEX_FUZZY_PID_UNO_TABLES_H",
        "#include <stdint.h>",
        '#include "progmem.h"',
        "",
        "namespace alex_uno {",
        "",
        "static const uint8_t N_E = %d;" % n_e,
        "static const uint8_t N_EC = %d;" % n_ec,
        "static const uint8_t N_OUTPUTS = %d;" % len(centroid.output_sets),
        "static const uint8_t N_OUT_SETS = %d;   // every output has this many sets"
        % centroid.output_sets[0],
        "",
        "// RECIP_Q28[j] = round(2**28 / (16384 + 256 j))",
        "static const uint16_t RECIP_Q28[%d] ALEX_PROGMEM = {" % len(RECIP_Q28),
    ]
    for start in range(0, len(RECIP_Q28), 10):
        lines.append("    " + ", ".join(str(v) for v in RECIP_Q28[start:start + 10]) + ",")
    lines.append("};")
    lines.append("")
    patterns, cell_codes = compact_plans(centroid)
    lines.append("// PATTERN_PLANS[pattern][triangle][entry]: a plan's entries (k << 5) | (v << 3)")
    lines.append("// | (o << 1) | n with k counted from the pattern's lowest set; 0x01 ends a plan")
    lines.append("static const uint8_t PATTERN_PLANS[%d][8][4] ALEX_PROGMEM = {" % len(patterns))
    for number, per_region in enumerate(patterns):
        halves = [", ".join("{" + ", ".join("0x%02x" % e for e in entries) + "}"
                            for entries in per_region[start:start + 4]) for start in (0, 4)]
        lines.append("    {" + halves[0] + ",  // %d" % number)
        lines.append("     " + halves[1] + "},")
    lines.append("};")
    lines.append("")
    lines.append("// CELL_PLANS[cell][output] = (pattern << 3) | lowest set,")
    lines.append("// cell = i * (N_EC - 1) + m")
    lines.append("static const uint8_t CELL_PLANS[%d][%d] ALEX_PROGMEM = {"
                 % (len(cell_codes), len(centroid.output_sets)))
    for start in range(0, len(cell_codes), 6):
        lines.append("    " + " ".join("{" + ", ".join("0x%02x" % c for c in codes) + "},"
                                       for codes in cell_codes[start:start + 6]))
    lines.append("};")
    lines.append("")
    lines.extend(fuzzy_formats(system, centroid))
    lines.append("")
    lines.append("}  // namespace alex_uno")
    lines.append("#endif")
    return "\n".join(lines) + "\n"


def main(argv):
    tool = "tools/gen_firmware_fuzzy_uno.py"
    stale = write_or_check(FORMATS_HEADER, render_formats(), argv, tool)
    return write_or_check(HEADER, render(), argv, tool) or stale


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
