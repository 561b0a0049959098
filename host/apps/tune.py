"""Tuning on the twin (issue 7 section 4): relay autotune, the seed's 4-step
method, and step metrics, for the forward and the steering controller.

Units. Every gain here is the brain's: per control tick (CONTROL_PERIOD_MS,
dt = 10 ms), output in PWM counts (before the motor output's deadband
compensation and boost, exactly where the brain's controllers sit), error in
encoder ticks of one wheel's progress. The brain's PID (shared/pid_uno.py) computes
    u = kp * e + ki * sum(e) + kd * (change of e per tick)
so a continuous PID (Kp, Ti, Td in seconds) becomes
    kp = Kp,  ki = Kp / Ti * dt = Kp / Ti_ticks,  kd = Kp * Td / dt = Kp * Td_ticks.
With Pu measured in control ticks, the seed's Tab 2-2 (Ki = 2 Kp / Pu,
Kd = Kp Pu / 8) therefore holds as printed in per-tick units: ki = 2 kp / Pu_ticks,
kd = kp Pu_ticks / 8.

Relay (Astrom-Hagglund). The brain runs its normal motion (the same profile,
loop structure, motor output shaping and sign handling as a MOVE or TURN),
but each wheel's controller is replaced by a relay with hysteresis h:
u = +d when e >= h, -d when e <= -h, unchanged in between. After the
reference has arrived, the error settles into a limit cycle of period Pu and
amplitude a; the describing function gives Ku = 4 d / (pi sqrt(a^2 - h^2)).
With 192 ticks per revolution a small d gives a limit cycle of one or two
ticks, which the encoder cannot resolve: then the result carries the
QUANTISATION warning and no gains are derived from it.
"""
import math

from host.sim.brain_slot import PythonBrain
from host.sim.courses import make_course
from host.sim.twin import Twin
from shared.drive import config
from shared.drive.brain import DriveBrain
from shared.drive.robot import Robot
from shared.errors import AlexError
from shared.pid_uno import GAIN_MAX_Q16, KD, KI
from shared.protocol.messages import STATE_DISCONNECTED, STATE_IDLE

AXES = {"forward": config.AXIS_FORWARD, "steering": config.AXIS_STEERING}
DT_S = config.CONTROL_PERIOD_MS / 1000.0

# The step each method drives (documented in docs/results.md): a 300 mm move
# at 200 mm/s, or a 90 deg turn on the spot at 90 deg/s.
STEP_DISTANCE_MM = 300
STEP_SPEED_MM_S = 200
STEP_ANGLE_DEG = 90
STEP_SPEED_DEG_S = 90
HOLD_MS = 2000               # watched after the reference has arrived
SETTLE_BAND_TICKS = 2        # settling time: within this of the target for good

# Relay
RELAY_HYSTERESIS_TICKS = 1
RELAY_HOLD_MS = 6000
RELAY_SKIP_MS = 1500         # transient after the reference arrives, not analysed
MIN_AMPLITUDE_TICKS = 5.0    # below it the encoder's quantisation swamps a
MIN_PERIOD_TICKS = 6         # below it the 10 ms sampling swamps Pu
MIN_CYCLES = 4
# The relay's d is the controller's output; the motor output adds the deadband
# compensation (pwm_deadband, 30) on top, so d beyond 255 - 30 only saturates.
MAX_AMPLITUDE = 255 - config.DEFAULT_PARAMS.pwm_deadband
AUTO_AMPLITUDES = (20, 40, 80, 120, 160, 200, MAX_AMPLITUDE)
AUTO_TARGET_TICKS = 6.0      # --amplitude auto: the first d whose limit cycle reaches this amplitude

WARN_QUANTISATION = "QUANTISATION"
WARN_NO_CYCLE = "NO_LIMIT_CYCLE"
WARN_IRREGULAR = "IRREGULAR_CYCLE"
WARN_SAMPLING = "SAMPLING"

# Kp up to what the Uno's PID holds (127.996 per tick, shared/pid_uno.py).
KP_LADDER = (1, 1.5, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 127)
KI_MAX = GAIN_MAX_Q16[KI] / 65536.0
KD_MAX = GAIN_MAX_Q16[KD] / 65536.0


def axis_value(name):
    if name not in AXES:
        raise AlexError(f"unknown axis {name!r}; use forward or steering")
    return AXES[name]


def tuning_settings(structure=config.STRUCTURE_PER_WHEEL, hold=True, fuzzy_system=None):
    """ALEX's default settings, with the end of motion switched off when the
    tuner watches the hold (settle_ticks -1 never holds). The speed
    feedforward is off: the seed's methods tune the feedback loop alone, and
    the feedforward only adds the PWM the reference's speed needs on top."""
    settings = config.DriveSettings(loop_structure=structure, fuzzy_system=fuzzy_system)
    settings.speed_feedforward_pwm = 0
    if hold:
        settings.settle_ticks = -1
        settings.settle_timeout_ms = 10 ** 9
    return settings


def make_twin(course=None, seed=0, settings=None, gains=None, params=None, on_tick=None):
    """A twin with a Python brain built from settings and gains (Robot's
    power-on applies the defaults, so the gains are set after it)."""
    robot = Robot(brain=DriveBrain(settings=settings or config.DriveSettings()))
    if gains is not None:
        robot.brain.set_gains(gains)
    return Twin(params=params, course=course or make_course("flat", seed), seed=seed,
                brain=PythonBrain(robot=robot), on_tick=on_tick)


def axis_gains(axis, pid, base=None):
    """Gains with this axis' (kp, ki, kd) set to pid (floats, per tick), the
    other axis left as in base (default ALEX's)."""
    base = base or config.DEFAULT_GAINS
    wire = list(base.to_wire())
    at = 0 if axis == config.AXIS_FORWARD else 3
    for i, value in enumerate(pid):
        wire[at + i] = int(round(value * 65536))
    wire[6] = 0
    return config.Gains(*wire)


def start_axis(brain, axis, distance_mm=None, angle_deg=None):
    if axis == config.AXIS_FORWARD:
        brain.start_move(STEP_DISTANCE_MM if distance_mm is None else distance_mm,
                         STEP_SPEED_MM_S)
    else:
        brain.start_turn(STEP_ANGLE_DEG if angle_deg is None else angle_deg, STEP_SPEED_DEG_S)


class StepTrace:
    """One control tick per row: time since the motion started, the reference
    and each wheel's progress (ticks), the PWMs."""

    def __init__(self, brain):
        self.brain = brain
        self.t0_ms = None
        self.time_ms = []
        self.reference = []
        self.left = []
        self.right = []
        self.left_pwm = []
        self.right_pwm = []
        self.ref_done_ms = None

    def __call__(self, twin):
        brain = self.brain
        if self.t0_ms is None:
            self.t0_ms = twin.now_ms
        t = twin.now_ms - self.t0_ms
        self.time_ms.append(t)
        self.reference.append(brain.reference_ticks)
        self.left.append(brain.left_sign * (brain.last_left - brain.start_left))
        self.right.append(brain.right_sign * (brain.last_right - brain.start_right))
        self.left_pwm.append(brain.left_pwm)
        self.right_pwm.append(brain.right_pwm)
        if self.ref_done_ms is None and brain.profile.done:
            self.ref_done_ms = t


def run_step(axis, pid, structure=config.STRUCTURE_PER_WHEEL, course="flat", seed=0,
             distance_mm=None, angle_deg=None, hold_ms=HOLD_MS, hold=True):
    """A MOVE (forward) or TURN (steering) with pid on that axis; watched until
    hold_ms after the reference arrives (hold=True), or until the motion ends."""
    gains = axis_gains(axis, pid)
    twin = make_twin(make_course(course, seed), seed, tuning_settings(structure, hold), gains)
    brain = twin.brain.robot.brain
    twin.run_ms(20)
    start_axis(brain, axis, distance_mm, angle_deg)
    trace = StepTrace(brain)
    twin.on_tick = trace

    def done(_):
        if brain.state in (STATE_IDLE, STATE_DISCONNECTED):
            return True
        return trace.ref_done_ms is not None and trace.time_ms[-1] >= trace.ref_done_ms + hold_ms

    twin.run_until(done, 60000)
    trace.target_ticks = brain.target_ticks
    trace.disconnected = brain.state == STATE_DISCONNECTED
    return trace


def step_metrics(trace, band_ticks=SETTLE_BAND_TICKS):
    """Rise time (10 % -> 90 % of the target), overshoot (% of the target, and
    ticks), settling time (from the start, until within band_ticks of the
    target for good) and the steady-state error at the end (ticks, worst
    wheel). The response is the mean of both wheels' progress (the robot's
    centre for forward, its rotation for steering)."""
    target = trace.target_ticks
    mean = [(l + r) / 2.0 for l, r in zip(trace.left, trace.right)]
    t = trace.time_ms

    def first(cond):
        for i, value in enumerate(mean):
            if cond(value):
                return t[i]
        return None

    t10 = first(lambda v: v >= 0.1 * target)
    t90 = first(lambda v: v >= 0.9 * target)
    rise = None if t10 is None or t90 is None else t90 - t10
    peak = max(mean) if mean else 0.0
    over_ticks = max(0.0, peak - target)
    settle = None
    for i in range(len(mean) - 1, -1, -1):
        if abs(target - mean[i]) > band_ticks:
            settle = t[i + 1] if i + 1 < len(t) else None
            break
    else:
        settle = t[0] if t else None
    if settle is not None and t90 is not None and settle < t90:
        settle = t90
    final = max(abs(target - trace.left[-1]), abs(target - trace.right[-1])) if mean else None
    errors = [target - v for v in mean]
    return {"target_ticks": target, "rise_ms": rise, "overshoot_pct":
            100.0 * over_ticks / target if target else 0.0, "overshoot_ticks": over_ticks,
            "settling_ms": settle, "steady_state_error_ticks": final,
            "peak_pwm": max([abs(p) for p in trace.left_pwm + trace.right_pwm] or [0]),
            "disconnected": bool(getattr(trace, "disconnected", False)),
            "band_ticks": band_ticks, "_errors": errors}


def oscillates(trace, hysteresis=1, min_crossings=4, min_amplitude=2.0):
    """Whether the error keeps oscillating in the hold after the reference
    arrived: at least min_crossings sign changes (beyond +-hysteresis ticks)
    and the last half of the hold still swinging by >= min_amplitude ticks."""
    if trace.ref_done_ms is None:
        return False
    target = trace.target_ticks
    hold = [target - (l + r) / 2.0 for tm, l, r in zip(trace.time_ms, trace.left, trace.right)
            if tm >= trace.ref_done_ms]
    crossings, sign = 0, 0
    for e in hold:
        s = 1 if e >= hysteresis else (-1 if e <= -hysteresis else 0)
        if s and sign and s != sign:
            crossings += 1
        if s:
            sign = s
    late = hold[len(hold) // 2:]
    swing = (max(late) - min(late)) / 2.0 if late else 0.0
    return crossings >= min_crossings and swing >= min_amplitude


# ---- relay -------------------------------------------------------------------

class RelayController:
    """Stands in for a WheelController: u = +-d with hysteresis, recording the error."""

    def __init__(self, amplitude, hysteresis=RELAY_HYSTERESIS_TICKS):
        self.amplitude = amplitude
        self.hysteresis = hysteresis
        self.output = amplitude
        self.errors = []
        self.outputs = []

    def reset(self):
        self.output = self.amplitude
        self.errors = []
        self.outputs = []

    def update(self, setpoint_ticks, measured_ticks):
        e = setpoint_ticks - measured_ticks
        if e >= self.hysteresis:
            self.output = self.amplitude
        elif e <= -self.hysteresis:
            self.output = -self.amplitude
        self.errors.append(e)
        self.outputs.append(self.output)
        return self.output


class RelayResult:
    def __init__(self, axis, amplitude_pwm, structure, course, seed):
        self.axis = axis
        self.amplitude_pwm = amplitude_pwm
        self.structure = structure
        self.course = course
        self.seed = seed
        self.hysteresis_ticks = RELAY_HYSTERESIS_TICKS
        self.ku = None
        self.pu_ticks = None
        self.osc_amplitude_ticks = None
        self.cycles = 0
        self.period_spread = None
        self.amplitude_spread = None
        self.warnings = []          # (NAME, sentence)
        self.tried = []             # (d, amplitude ticks) of --amplitude auto

    @property
    def reliable(self):
        return self.ku is not None and not self.warnings

    @property
    def pu_s(self):
        return None if self.pu_ticks is None else self.pu_ticks * DT_S

    def to_dict(self):
        out = {"axis": self.axis, "relay_amplitude_pwm": self.amplitude_pwm,
               "hysteresis_ticks": self.hysteresis_ticks,
               "structure": config.STRUCTURE_NAMES[self.structure], "course": self.course,
               "seed": self.seed, "ku_pwm_per_tick": self.ku, "pu_ticks": self.pu_ticks,
               "pu_s": self.pu_s, "oscillation_amplitude_ticks": self.osc_amplitude_ticks,
               "cycles": self.cycles, "period_spread": self.period_spread,
               "amplitude_spread": self.amplitude_spread,
               "warnings": [{"name": n, "message": m} for n, m in self.warnings],
               "reliable": self.reliable, "auto_tried": self.tried}
        out["gains"] = zn_gains(self.ku, self.pu_ticks) if self.reliable else None
        return out


def analyse_cycle(errors, hysteresis=RELAY_HYSTERESIS_TICKS):
    """(periods, amplitudes) of the limit cycle in a relay's error record:
    a cycle runs from one upward crossing of zero to the next."""
    ups = [i for i in range(1, len(errors)) if errors[i - 1] < 0 <= errors[i]]
    periods, amplitudes = [], []
    for a, b in zip(ups, ups[1:]):
        chunk = errors[a:b]
        periods.append(b - a)
        amplitudes.append((max(chunk) - min(chunk)) / 2.0)
    return periods, amplitudes


def relay_test(axis_name="forward", amplitude=None, structure=config.STRUCTURE_PER_WHEEL,
               course="flat", seed=0):
    """The relay experiment. amplitude None: --amplitude auto, the smallest of
    AUTO_AMPLITUDES whose limit cycle is readable (no warning) and reaches
    AUTO_TARGET_TICKS of amplitude; if none is, the largest, with its warnings."""
    axis = axis_value(axis_name)
    if amplitude is None:
        tried = []
        result = None
        for d in AUTO_AMPLITUDES:
            result = _relay_once(axis_name, axis, d, structure, course, seed)
            tried.append((d, result.osc_amplitude_ticks))
            if result.reliable and result.osc_amplitude_ticks >= AUTO_TARGET_TICKS:
                break
        result.tried = tried
        return result
    if not 1 <= amplitude <= MAX_AMPLITUDE:
        raise AlexError(f"--amplitude must be 1..{MAX_AMPLITUDE} PWM (255 less the deadband "
                        f"compensation), got {amplitude}")
    return _relay_once(axis_name, axis, amplitude, structure, course, seed)


def _relay_once(axis_name, axis, d, structure, course, seed):
    result = RelayResult(axis_name, d, structure, course, seed)
    twin = make_twin(make_course(course, seed), seed, tuning_settings(structure))
    brain = twin.brain.robot.brain
    relays = (RelayController(d), RelayController(d))
    controllers = list(brain.controllers)
    controllers[axis] = relays
    brain.controllers = tuple(controllers)
    twin.run_ms(20)
    start_axis(brain, axis, 100 if axis == config.AXIS_FORWARD else None,
               45 if axis == config.AXIS_STEERING else None)
    marks = []

    def mark(_):
        marks.append(brain.profile.done)

    twin.on_tick = mark
    twin.run_until(lambda _: brain.state == STATE_DISCONNECTED or
                   (brain.profile.done and len(marks) > 0 and
                    marks.count(True) * config.CONTROL_PERIOD_MS >= RELAY_HOLD_MS), 60000)
    if brain.state == STATE_DISCONNECTED:
        result.warnings.append((WARN_NO_CYCLE, "the autopilot disconnected during the relay "
                                "test (the wheels drifted apart)"))
        return result
    errors = relays[0].errors
    first_done = marks.index(True) if True in marks else len(marks)
    skip = first_done + RELAY_SKIP_MS // config.CONTROL_PERIOD_MS
    # marks[i] belongs to the tick whose update appended errors[i] (the relay
    # is updated once per control tick while the motion runs).
    errors = errors[skip:]
    periods, amplitudes = analyse_cycle(errors)
    result.cycles = len(periods)
    if len(periods) < MIN_CYCLES:
        swing = (max(errors) - min(errors)) / 2.0 if errors else 0.0
        result.osc_amplitude_ticks = swing
        result.warnings.append((WARN_NO_CYCLE, "no sustained limit cycle (%d cycles, swing "
                                "%.1f ticks): stiction holds the wheels; raise --amplitude"
                                % (len(periods), swing)))
        return result
    pu = _median(periods)
    a = _median(amplitudes)
    result.pu_ticks = pu
    result.osc_amplitude_ticks = a
    result.period_spread = (max(periods) - min(periods)) / pu
    result.amplitude_spread = (max(amplitudes) - min(amplitudes)) / a if a else None
    h = RELAY_HYSTERESIS_TICKS
    if a > h:
        result.ku = 4.0 * d / (math.pi * math.sqrt(a * a - h * h))
    if a < MIN_AMPLITUDE_TICKS:
        result.warnings.append((WARN_QUANTISATION, "the limit cycle's amplitude is %.1f ticks "
                                "(< %.0f): encoder quantisation at %d ticks/rev makes Ku and "
                                "Pu unreliable; raise --amplitude" % (
                                    a, MIN_AMPLITUDE_TICKS, config.DEFAULT_PARAMS.ticks_per_rev)))
    if pu < MIN_PERIOD_TICKS:
        result.warnings.append((WARN_SAMPLING, "Pu is %.1f control ticks (< %d): the 10 ms "
                                "sampling cannot resolve it" % (pu, MIN_PERIOD_TICKS)))
    if result.period_spread > 0.25 or (result.amplitude_spread or 0) > 0.5:
        result.warnings.append((WARN_IRREGULAR, "the limit cycle is irregular (period spread "
                                "%.0f %%, amplitude spread %.0f %%)" % (
                                    100 * result.period_spread,
                                    100 * (result.amplitude_spread or 0))))
    return result


def _median(values):
    s = sorted(values)
    n = len(s)
    return s[n // 2] if n % 2 else (s[n // 2 - 1] + s[n // 2]) / 2.0


def zn_gains(ku, pu_ticks):
    """Tab 2-2 (P, PI, PID) and Tyreus-Luyben (PI, PID), per control tick:
    ki = kp / Ti_ticks, kd = kp * Td_ticks."""
    if ku is None or pu_ticks is None:
        return None
    pu = float(pu_ticks)
    rows = {}
    kp = 0.50 * ku
    rows["P"] = (kp, 0.0, 0.0)
    kp = 0.45 * ku
    rows["PI"] = (kp, 1.2 * kp / pu, 0.0)
    kp = 0.60 * ku
    rows["PID"] = (kp, 2.0 * kp / pu, kp * pu / 8.0)
    kp = ku / 3.2
    rows["TL-PI"] = (kp, kp / (2.2 * pu), 0.0)
    kp = ku / 2.2
    rows["TL-PID"] = (kp, kp / (2.2 * pu), kp * pu / 6.3)
    return {name: {"kp": g[0], "ki": g[1], "kd": g[2]} for name, g in rows.items()}


# ---- the seed's 4-step method ------------------------------------------------

class StepRecord:
    def __init__(self, number, text, pid, changed, marker, metrics):
        self.number = number
        self.text = text
        self.pid = tuple(pid)
        self.changed = changed      # index of the gain this step moved
        self.marker = marker        # "▲" or "▼"
        self.metrics = metrics

    def to_dict(self, axis_name):
        m = dict(self.metrics)
        m.pop("_errors", None)
        return {"step": self.number, "text": self.text, "axis": axis_name,
                "kp": self.pid[0], "ki": self.pid[1], "kd": self.pid[2],
                "changed": ("kp", "ki", "kd")[self.changed], "marker": self.marker,
                "metrics": m}


def four_step(axis_name="forward", structure=config.STRUCTURE_PER_WHEEL, course="flat",
              seed=0, log=None):
    """The seed's new method (section 2.5.1.3), automated on the twin's step:
      1. raise Kp (KP_LADDER) until the error oscillates (oscillates());
      2. halve it;
      3. raise Ki (doubling from Kp/1000) until the offset is gone: the
         steady-state error <= 1 tick and the hold not oscillating;
      4. raise Kd (doubling from Kp/64) while the overshoot + settling score
         improves ("a little": it stops at the first step that does not help).
    Returns the list of StepRecords; the last holds the tuned gains."""
    axis = axis_value(axis_name)
    steps = []

    def trial(pid):
        trace = run_step(axis, pid, structure, course, seed)
        if log:
            log(pid)
        return trace, step_metrics(trace)

    kp_osc = None
    for kp in KP_LADDER:
        trace, metrics = trial((kp, 0.0, 0.0))
        if oscillates(trace):
            kp_osc = kp
            break
    if kp_osc is None:
        kp_osc = KP_LADDER[-1]
        note = " (no oscillation up to %g: stopped there)" % kp_osc
    else:
        note = ""
    steps.append(StepRecord(1, "Increase Kp until the %s error oscillates%s." % (
        axis_name, note), (kp_osc, 0.0, 0.0), 0, "▲", metrics))
    kp = kp_osc / 2.0
    trace, metrics = trial((kp, 0.0, 0.0))
    steps.append(StepRecord(2, "Half the Kp to allow a quarter amplitude decay response.",
                            (kp, 0.0, 0.0), 0, "▼", metrics))
    ki = 0.0
    best = metrics
    candidate = kp / 1000.0
    while candidate <= min(kp / 2.0, KI_MAX):
        trace, m = trial((kp, candidate, 0.0))
        if m["steady_state_error_ticks"] is not None and m["steady_state_error_ticks"] <= 1 \
                and not oscillates(trace) and not m["disconnected"]:
            ki, best = candidate, m
            break
        candidate *= 2.0
    if ki == 0.0:
        text = "Increase Ki until the offset is corrected (no Ki up to Kp/2 corrected it; Ki 0)."
    else:
        text = "Increase Ki until the offset is corrected."
    steps.append(StepRecord(3, text, (kp, ki, 0.0), 1, "▲", best))

    def score(m):
        if m["disconnected"] or m["settling_ms"] is None:
            return float("inf")
        return m["overshoot_pct"] + m["settling_ms"] / 100.0

    kd = 0.0
    kd_best = best
    candidate = kp / 64.0
    while candidate <= min(4 * kp, KD_MAX):
        trace, m = trial((kp, ki, candidate))
        if score(m) < score(kd_best) and not oscillates(trace):
            kd, kd_best = candidate, m
            candidate *= 2.0
        else:
            break
    steps.append(StepRecord(4, "Increase Kd but not too much because it is susceptible to "
                            "noise.", (kp, ki, kd), 2, "▲", kd_best))
    return steps


def format_step_table(records, axis_name):
    """The seed's tables (section 2.5.2): the six gains, the changed one marked."""
    axis = axis_value(axis_name)
    lines = []
    for rec in records:
        lines.append("| Step %d: %s | | | |" % (rec.number, rec.text))
        lines.append("|---|---|---|---|")
        for ctl, names, this in (("Forward Controller", ("Kp_f", "Ki_f", "Kd_f"),
                                  config.AXIS_FORWARD),
                                 ("Steering Controller", ("Kp_a", "Ki_a", "Kd_a"),
                                  config.AXIS_STEERING)):
            for i, name in enumerate(names):
                if this == axis:
                    value = _num(rec.pid[i]) + (rec.marker if i == rec.changed else "")
                else:
                    value = "0"
                lines.append("| %s | %s | %s | |" % (ctl if i == 0 else "", name, value))
        m = rec.metrics
        lines.append("  step response: rise %s ms, overshoot %.2f %%, settling %s ms, "
                     "steady-state error %s ticks" % (
                         m["rise_ms"], m["overshoot_pct"], m["settling_ms"],
                         m["steady_state_error_ticks"]))
        lines.append("")
    return "\n".join(lines)


def _num(x):
    if x == 0:
        return "0"
    if abs(x) >= 1:
        return ("%.3f" % x).rstrip("0").rstrip(".")
    return "%.3g" % x


def tuned_gains(structure=config.STRUCTURE_PER_WHEEL, seed=0):
    """ALEX's `tuned` base gains: the 4-step method on flat ground for both
    axes, as (forward (kp, ki, kd), steering (kp, ki, kd))."""
    forward = four_step("forward", structure, "flat", seed)[-1].pid
    steering = four_step("steering", structure, "flat", seed)[-1].pid
    return forward, steering
