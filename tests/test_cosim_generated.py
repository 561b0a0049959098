"""The co-simulation agrees on scripts nobody wrote (issue 17): hypothesis
draws console scripts from the whole command language, with a course and a
seed (tests/cosim_scripts.py), and each runs with `alex twin --script` on the
Python brain and on the firmware ELF in simavr. The nine brain columns of the
traces must agree row for row at tolerance 0, and the console must print the
same; a late control tick of the firmware (host/sim/avr/firmware_brain.py
LateTickError) fails the case too.

200 cases in CI (derandomized: no random seed, a rerun draws the same), 2,000 with --slow;
ALEX_COSIM_EXAMPLES=N runs N, and ALEX_COSIM_SEED=S draws another
sequence (seeded, not derandomized). A failure is shrunk, and the minimal
case is printed with its course, seed, the first differing row and the
commands that replay it (docs/twin.md, "The co-simulation")."""
import os
import re

from hypothesis import HealthCheck, given, note, seed as hypothesis_seed, settings

from cosim_scripts import BAD_LINES, SCENARIOS, cases
from host.sim.avr.firmware_brain import LateTickError
from host.sim.twin import TRACE_COLUMNS
from shared.protocol import messages as m
from test_cosim import build_sketch
from test_cosim_diff import NINE, run

CI_EXAMPLES = 200
SLOW_EXAMPLES = 2000


def wanted_examples(config):
    if os.environ.get("ALEX_COSIM_EXAMPLES"):
        return int(os.environ["ALEX_COSIM_EXAMPLES"])
    return SLOW_EXAMPLES if config.getoption("--slow") else CI_EXAMPLES


def first_difference(python, firmware):
    for i, (want, got) in enumerate(zip(python, firmware)):
        if got != want:
            return i
    return None if len(python) == len(firmware) else min(len(python), len(firmware))


def describe_row(rows, i):
    if i >= len(rows):
        return "(no row: the trace ends after %d rows)" % (len(rows) - 1)
    return " ".join("%s=%s" % pair for pair in zip(TRACE_COLUMNS[:NINE], rows[i]))


# The line `telemetry` prints: the latest sample the host has received. Which
# one that is depends on when its last byte left the UART, to well under a
# ms: the Python brain's UART moves whole bytes per 1 ms step at 115200 baud,
# the firmware's sends from its pass's cycle at 117,647 (U2X), so at one
# simulated time one brain's host may have a sample the other's gets 85 us
# later (docs/twin.md, "The co-simulation", what the generated test
# compares). The samples themselves are the brains' (the trace agrees); the
# line is compared as "a sample was shown".
SAMPLE_LINE = re.compile(r"^seq \d+  t \d+ ms  state .*$", re.M)


def console(text):
    return SAMPLE_LINE.sub("seq ...  (the latest telemetry sample)", text)


def moved(rows):
    return any(int(r[1]) in m.MOTION_STATES and (r[4], r[5]) != ("0", "0") for r in rows[1:])


def test_generated_scripts_trace_alike_on_the_python_brain_and_the_firmware(
        tmp_path, request):
    elf = build_sketch()
    examples = wanted_examples(request.config)
    tally = {"cases": 0, "moved": 0}

    def check(case):
        note(repr(case))
        note("replay:\n" + case.replay())
        tally["cases"] += 1
        code_py, python, out_py, err_py = run(tmp_path, "case", case.course, case.text, None,
                                              seed=case.seed)
        try:
            code_fw, firmware, out_fw, err_fw = run(tmp_path, "case", case.course, case.text,
                                                    str(elf), seed=case.seed)
        except LateTickError as error:
            raise AssertionError("the firmware's %s\n%r" % (error, case)) from None
        tally["moved"] += moved(python)
        i = first_difference(python, firmware)
        assert i is None, (
            "the traces differ first at row %d of %d (python) / %d (firmware):\n"
            "  python   %s\n  firmware %s\n%r" % (
                i, len(python) - 1, len(firmware) - 1, describe_row(python, i),
                describe_row(firmware, i), case))
        assert (code_fw, console(out_fw), err_fw) == (code_py, console(out_py), err_py), (
            "the traces agree, the consoles do not:\n--- python (exit %d)\n%s%s\n"
            "--- firmware (exit %d)\n%s%s\n%r" % (code_py, out_py, err_py, code_fw, out_fw,
                                                  err_fw, case))

    explore = os.environ.get("ALEX_COSIM_SEED")
    test = given(case=cases())(check)
    test = settings(max_examples=examples, deadline=None, database=None,
                    derandomize=explore is None, print_blob=False, report_multiple_bugs=False,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])(test)
    if explore is not None:
        test = hypothesis_seed(int(explore))(test)
    test()
    # the comparison is a real one: most cases drive the robot
    assert tally["cases"] >= examples and tally["moved"] >= tally["cases"] // 2, tally


# -- the generator itself (no simulation) --------------------------------------
def draw_all(strategy, count):
    drawn = []

    @settings(max_examples=count, derandomize=True, database=None, deadline=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(value=strategy)
    def collect(value):
        drawn.append(value)
    collect()
    return drawn


def test_the_generator_covers_the_command_language():
    """Over 150 derandomized cases: every command word, every course, long
    sleeps, a bad last line (the scenarios' shapes: the test below)."""
    from host.sim.courses import COURSE_NAMES
    drawn = draw_all(cases(), 150)
    lines = [line for case in drawn for line in case.lines]
    words = {line.split()[0] for line in lines}
    assert words >= {"f", "b", "l", "r", "goto", "drive", "stop", "clear", "gains", "params",
                     "telemetry", "save", "wait", "sleep", "status"}, words
    assert {case.course for case in drawn} == set(COURSE_NAMES)
    assert any(line.startswith("sleep 2") for line in lines)                  # long sleeps
    assert any(case.lines[-1] in BAD_LINES for case in drawn)                 # a bad last line
    assert len(drawn) >= 150 and all(3 <= len(case.lines) for case in drawn)


def test_each_scenario_is_drawn_as_the_issue_describes_it():
    assert len(SCENARIOS) == 7           # each one of cases()'s blocks (cosim_scripts.blocks)
    motion = ("f", "b", "l", "r", "goto", "drive")
    for lines in draw_all(SCENARIOS["stop mid-turn"](), 30):
        assert lines[0].split()[0] in ("l", "r", "goto") and lines[1].startswith("sleep")
        assert lines[2] == "stop"
    for lines in draw_all(SCENARIOS["fuzzy toggle mid-motion"](), 30):
        assert lines[0].startswith("gains set fuzzy=") and lines[1].split()[0] in motion
        assert lines[3].startswith("gains set fuzzy=") and lines[3] != lines[0]
    for lines in draw_all(SCENARIOS["clear after a disconnect"](), 30):
        assert lines[0] == "stop" and "clear" in lines
        before = lines[:lines.index("clear")]
        assert any("disconnect_limit_ticks=" in line or "kp_f=0 ki_f=0 kd_f=0" in line
                   for line in before) and before[-1].startswith("wait")
    for lines in draw_all(SCENARIOS["params at rest"](), 30):
        assert lines[0] == "stop" and lines[1].startswith("params set ")
    for lines in draw_all(SCENARIOS["telemetry rate changes"](), 30):
        assert lines[0].startswith("telemetry") and lines[3].startswith("telemetry")
        assert lines[-1] == "telemetry"


def test_every_gain_and_parameter_is_drawn_at_its_edges_past_them_and_inside():
    from cosim_scripts import GAIN_NAMES, PARAM_NAMES, field, gain_values, param_assignments
    from shared.fixed import ONE_Q16
    for name in GAIN_NAMES:
        if name == "fuzzy":
            continue
        low, high = field("SET_GAINS", name + "_q16")
        values = {round(float(text) * ONE_Q16) for text in draw_all(gain_values(name), 150)}
        assert {low, high, low - 1, high + 1} <= values, name
        assert any(low < v < high for v in values), name
    for name in PARAM_NAMES:
        low, high = field("SET_PARAMS", name)
        lines = draw_all(param_assignments((name,)), 150)
        values = {int(line.split("=")[1]) for line in lines}
        assert {low, high, low - 1, high + 1} <= values, name
        assert any(low < v < high for v in values), name
