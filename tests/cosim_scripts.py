"""Hypothesis strategies over the console language (host/console/), for the
generated differential test of the co-simulation (tests/test_cosim_generated.py).

cases() draws a Case: a console script, a course and a seed. A script is a
list of blocks, each one or a few lines, drawn from the whole command
language: f/b, l/r, goto, drive, stop, clear, gains (show, set: the fuzzy
switch and every gain at its range's edges, just past them, and inside),
params (show, set: the same), telemetry (on at rates from 1 to 500 Hz and
past, off, the last sample), save, status, wait and sleep; and from these
scenarios: a gain or the fuzzy switch changed mid-motion, STOP mid-turn,
CLEAR after a disconnect, SET_PARAMS applied at rest and refused mid-motion,
telemetry rate changes mid-motion. Bad values the console or the host side
refuses (a NACK, an "out of range") are commands like any other; a line the
console cannot parse ends the run (exit 2), so it only comes last.

Every block is short in simulated time (sleeps up to 2.5 s, waits with a
timeout of at most 3 s), and a script has at most MAX_BLOCKS blocks, so a
case simulates a few seconds and 200 fit in CI (the figures in
docs/twin.md, "The co-simulation").

The ranges come from shared/protocol/messages.py (the wire's fields) and
host/link/gains.py (the gains' operator names), never copied.
"""
from hypothesis import strategies as st

from host.link.gains import GAIN_NAMES
from host.sim.courses import COURSE_NAMES
from shared.fixed import ONE_Q16
from shared.protocol import messages as m

MAX_BLOCKS = 10
MAX_SLEEP_S = 2.5
MAX_WAIT_S = 3.0


def field(command, name):
    """(lowest, highest) of a command's field, from the message table."""
    spec = m.BY_NAME[command]
    index = spec.field_names.index(name)
    return spec.fields[index][m.FIELD_MIN], spec.fields[index][m.FIELD_MAX]


def edged(low, high, inside=None, past=(-1, 1)):
    """Whole numbers at the range's edges, one past them (`past`: which
    sides; the host refuses these, nothing is sent), and inside the range
    (`inside`: a narrower range the robot's motions are mostly drawn from, so
    that scripts stay short; the whole range too)."""
    edges = [low, high, low + 1, high - 1]
    options = [st.sampled_from(edges), st.integers(low, high)]
    if inside is not None:
        options.append(st.integers(*inside))
        options.append(st.integers(*inside))
    beyond = [low - 1] * (-1 in past) + [high + 1] * (1 in past)
    if beyond:
        options.append(st.sampled_from(beyond))
    return st.one_of(options)


def positive_edged(low, high, inside):
    """A console magnitude (f/b/l/r take no sign: a negative one is a bad
    line): 0 up to the wire's highest, and one past it."""
    return edged(max(0, low), high, inside, past=(1,))


# -- values ------------------------------------------------------------------
DISTANCE = field("MOVE", "distance_mm")
MOVE_SPEED = field("MOVE", "speed_mm_s")
ANGLE = field("TURN", "angle_deg")
TURN_SPEED = field("TURN", "speed_deg_s")
GOTO_SPEED = field("GOTO_SETPOINT", "speed_mm_s")
PWM = field("DRIVE_OPEN_LOOP", "left_pwm")
DRIVE_MS = field("DRIVE_OPEN_LOOP", "duration_ms")
RATE = field("SET_TELEMETRY", "rate_hz")


def distances():
    return positive_edged(DISTANCE[0], DISTANCE[1], (1, 700))


def move_speeds():
    return edged(MOVE_SPEED[0], MOVE_SPEED[1], (60, 400))


def angles():
    return positive_edged(ANGLE[0], ANGLE[1], (1, 180))


def turn_speeds():
    return edged(TURN_SPEED[0], TURN_SPEED[1], (30, 240))


def gain_range(name):
    low, high = field("SET_GAINS", name + "_q16")
    return low, high


def gain_values(name):
    """A gain in the operator's units, written exactly (a Q16.16 value has a
    finite decimal form): its range's edges, one step past each, inside, a
    negative one (the host refuses those outside, nothing is sent)."""
    low, high = gain_range(name)
    inside = st.integers(low, high)
    typical = st.integers(low, min(high, 20 * ONE_Q16))
    q16 = st.one_of(st.sampled_from([low, high, low - 1, high + 1, -ONE_Q16]),
                    inside, typical, typical)
    return q16.map(lambda q: repr(q / ONE_Q16))


def gain_assignments():
    def one(name):
        if name == "fuzzy":
            return st.sampled_from(["on", "off", "1", "0"]).map(
                lambda v: "fuzzy=" + v)
        return gain_values(name).map(lambda v, n=name: "%s=%s" % (n, v))
    names = st.lists(st.sampled_from(GAIN_NAMES), min_size=1, max_size=3, unique=True)
    return names.flatmap(lambda ns: st.tuples(*[one(n) for n in ns])).map(
        lambda parts: "gains set " + " ".join(parts))


PARAM_NAMES = m.BY_NAME["SET_PARAMS"].field_names
# inside each parameter's range, what a robot like ALEX might be told
PARAM_TYPICAL = {"wheel_diameter_um": (55000, 75000), "track_um": (120000, 160000),
                 "ticks_per_rev": (150, 400), "disconnect_limit_ticks": (1, 80),
                 "pwm_deadband": (0, 60)}


def param_assignments(names=PARAM_NAMES):
    def one(name):
        low, high = field("SET_PARAMS", name)
        return edged(low, high, PARAM_TYPICAL[name]).map(lambda v, n=name: "%s=%d" % (n, v))
    chosen = st.lists(st.sampled_from(names), min_size=1, max_size=2, unique=True)
    return chosen.flatmap(lambda ns: st.tuples(*[one(n) for n in ns])).map(
        lambda parts: "params set " + " ".join(parts))


def seconds(high, fine=True):
    """Seconds as the console reads them: hundredths up to `high`, and 0."""
    hundredths = st.integers(0, int(high * 100))
    if fine:
        hundredths = st.one_of(hundredths, st.integers(1, 30))
    return hundredths.map(lambda h: "%g" % (h / 100.0))


# -- lines -------------------------------------------------------------------
def moves():
    return st.tuples(st.sampled_from(["f", "b"]), distances(),
                     st.none() | move_speeds()).map(
        lambda t: "%s %d" % t[:2] + ("" if t[2] is None else " %d" % t[2]))


def turns():
    return st.tuples(st.sampled_from(["l", "r"]), angles(),
                     st.none() | turn_speeds()).map(
        lambda t: "%s %d" % t[:2] + ("" if t[2] is None else " %d" % t[2]))


def gotos():
    return st.tuples(st.sampled_from(m.SETPOINTS + tuple(s.lower() for s in m.SETPOINTS)),
                     st.none() | edged(GOTO_SPEED[0], GOTO_SPEED[1], (60, 400))).map(
        lambda t: "goto %s" % t[0] + ("" if t[1] is None else " %d" % t[1]))


def drives():
    pwm = edged(PWM[0], PWM[1], (-200, 200))
    duration = st.none() | edged(DRIVE_MS[0], DRIVE_MS[1], (1, 1500))
    return st.tuples(pwm, pwm, duration).map(
        lambda t: "drive %d %d" % t[:2] + ("" if t[2] is None else " %d" % t[2]))


def motions():
    return st.one_of(moves(), turns(), gotos(), drives())


def turning_motions():
    return st.one_of(turns(), gotos())


def sleeps():
    return seconds(MAX_SLEEP_S).map(lambda s: "sleep " + s)


def waits():
    return seconds(MAX_WAIT_S, fine=False).map(lambda s: "wait " + s)


def telemetry_lines():
    rates = edged(RATE[0] + 1, RATE[1], (1, 100), past=(1,))   # "on 0" is a bad line
    return st.one_of(rates.map(lambda r: "telemetry on %d" % r),
                     st.sampled_from(["telemetry off", "telemetry"]))


SIMPLE = ["stop", "clear", "status", "gains", "params", "save", "telemetry"]


def single_lines():
    return st.one_of(motions(), sleeps(), waits(), st.sampled_from(SIMPLE),
                     gain_assignments(), param_assignments(), telemetry_lines())


# -- scenarios: lists of lines -----------------------------------------------
def short_sleeps():
    return seconds(0.9).map(lambda s: "sleep " + s)


def mid_motion_gains():
    """A gain or the fuzzy switch changed while a motion runs."""
    return st.tuples(motions(), short_sleeps(), gain_assignments(), waits()).map(list)


def fuzzy_toggle_mid_motion():
    """The fuzzy switch set, a motion, then the switch flipped while it runs."""
    return st.tuples(st.booleans(), motions(), short_sleeps(), waits()).map(
        lambda t: ["gains set fuzzy=%s" % ("on" if t[0] else "off"), t[1], t[2],
                   "gains set fuzzy=%s" % ("off" if t[0] else "on"), t[3]])


def stop_mid_turn():
    return st.tuples(turning_motions(), short_sleeps(), st.just("stop"), short_sleeps(),
                     st.sampled_from(["clear", "status", "wait 1"])).map(list)


def clear_after_disconnect():
    """A disconnect (a limit of a few ticks, or no feedback at all on the
    bumps), then CLEAR, and a motion after it."""
    limit = st.integers(1, 6).map(lambda n: ["params set disconnect_limit_ticks=%d" % n])
    open_loop = st.just(["gains set kp_f=0 ki_f=0 kd_f=0", "gains set kp_a=0 ki_a=0 kd_a=0"])
    return st.tuples(st.one_of(limit, open_loop), motions(), waits(), st.just("clear"),
                     st.one_of(motions(), st.just("status"))).map(
        lambda t: ["stop"] + t[0] + list(t[1:]))


def params_at_rest():
    """SET_PARAMS applied (at rest) then a motion on the new geometry."""
    return st.tuples(st.just("stop"), param_assignments(), motions(), waits()).map(list)


def settings_refused_mid_motion():
    return st.tuples(motions(), short_sleeps(),
                     st.one_of(param_assignments(), st.just("save"), st.just("clear")),
                     waits()).map(list)


def telemetry_changes():
    return st.tuples(telemetry_lines(), motions(), short_sleeps(), telemetry_lines(),
                     short_sleeps(), st.just("telemetry")).map(list)


SCENARIOS = {
    "gains mid-motion": mid_motion_gains,
    "fuzzy toggle mid-motion": fuzzy_toggle_mid_motion,
    "stop mid-turn": stop_mid_turn,
    "clear after a disconnect": clear_after_disconnect,
    "params at rest": params_at_rest,
    "settings refused mid-motion": settings_refused_mid_motion,
    "telemetry rate changes": telemetry_changes,
}

# Lines the console cannot turn into a command: the run ends there (exit 2).
BAD_LINES = ["f -5", "l -90", "goto XX", "telemetry on 0", "sleep -1", "sleep 3601",
             "wait x", "gains set kp_f=abc", "gains set kp_f=nan", "gains set kq=1",
             "gains set fuzzy=maybe",
             "params set track_um=1.5", "params set tracks=1", "drive 1", "frobnicate"]


def blocks(exclude=()):
    scenarios = [make() for name, make in sorted(SCENARIOS.items()) if name not in exclude]
    single = single_lines().map(lambda line: [line])
    return st.one_of([single, single] + scenarios)


class Case:
    """A script, a course and a seed: replayable with `alex twin --script`."""

    def __init__(self, lines, course, seed):
        self.lines = lines
        self.course = course
        self.seed = seed

    @property
    def text(self):
        return "".join(line + "\n" for line in self.lines)

    def replay(self, firmware="firmware_arduino/build/alex.elf"):
        """The shell lines that replay it on both brains."""
        quoted = self.text.replace("'", "'\\''")
        base = "printf '%s' | alex twin --script - --course %s --seed %d" % (
            quoted.replace("\n", "\\n"), self.course, self.seed)
        return "%s --trace python.csv --force\n%s --trace firmware.csv --force --firmware %s" % (
            base, base, firmware)

    def __repr__(self):
        return "Case(course=%r, seed=%d, script=\n%s)" % (self.course, self.seed,
                                                          self.text.rstrip("\n"))


@st.composite
def cases(draw, exclude=()):
    """exclude: SCENARIOS' names to leave out (a diagnosis; the test takes all)."""
    script = []
    for block in draw(st.lists(blocks(exclude), min_size=3, max_size=MAX_BLOCKS)):
        script.extend(block)
    if draw(st.integers(0, 19)) == 0:
        script.append(draw(st.sampled_from(BAD_LINES)))
    course = draw(st.sampled_from(COURSE_NAMES))
    seed = draw(st.one_of(st.integers(0, 99), st.sampled_from([0, 2 ** 31 - 1])))
    return Case(script, course, seed)
