"""The controller matrix on the twin (issue 7 section 5): what keeps the
autopilot engaged?

Courses. N courses, the same for every configuration: course i is of kind
COURSE_KINDS[i % 5] (flat, up, down, bumps, maze), its details and the
plant's seed drawn from course_seed(S, i) = S * 1000 + i. Nothing about a
course depends on the configuration that drives it.

A run. The robot (a fresh twin: Python brain in the slot, default plant
parameters) waits 20 ms, then MOVEs the course's length (Course.length_mm,
rounded to mm: all its features and its flat tail) at RUN_SPEED_MM_S; the run
ends when the brain leaves MOVING (IDLE: arrived and settled, or its settle
timeout; DISCONNECTED: the wheels disagreed by more than
disconnect_limit_ticks, 40) or at a timeout; the final pose is read REST_MS
later, when the robot has come to rest. Reported per run:
    disconnected          the autopilot disconnected
    final_error_mm        plant truth: hypot(path_mm - distance, y_mm)
    final_error_ticks     encoders: worst wheel's |target - progress|
    heading_error_deg     plant truth: |heading| (the move is straight)
    overshoot_pct         (max mean progress - target) / target, >= 0
    settle_ms             from the reference's arrival to the end of the motion
    peak_pwm              max |PWM| of either wheel
A disconnected run keeps its final errors (the robot stopped short: that is
the result) but has no overshoot or settle time.

Configurations. structure single|per_wheel x controller x base gains
seed|tuned, plus ALEX's default (DriveSettings() + config.DEFAULT_GAINS):
    pid                 the Uno's PID on the base gains (fuzzy off)
    fuzzy_pid           the seed's Tab 3.1-3.3 as printed around the base gains
    fuzzy_pid_mirrored  the same with Tab 3.1's sign flipped
    pid_stiff           the same PID with each gain fixed at the top of the fuzzy
                        range (base + 3 * scale)
The fuzzy quantisation (ke, kec) is the seed's (seed_tuning); the output
scales are FuzzyTuning.around(forward base gains) (spread 0.5, as config.py
builds SEED_GAINS), shared by both axes as the Gains record carries one set.
`tuned` is the seed's 4-step method (host/apps/tune.py, four_step) run on
flat ground (per_wheel) for both axes, computed in the run.

Speed: the brain runs unchanged (its fuzzy-PID is the Uno's closed-form
path, cheap enough without a memo). The runs of one course share the plant's
terrain cache (share_terrain), and run_lockstep skips the brain slot's idle
UART work. tests/test_compare.py checks these against the plain path for
equality.
"""
import math
import multiprocessing
import sys
import time

from host.apps import tune
from host.sim.courses import make_course
from shared.drive import config
from shared.drive.controllers import tuned_range_q16
from shared.fuzzy_pid import FuzzyTuning, SEED_ERROR_MAX_TICKS, SEED_ERROR_STEP_MAX_TICKS, \
    seed_tuning
from shared.fuzzy_pid_rules import build_seed_system
from shared.protocol.messages import STATE_DISCONNECTED, STATE_MOVING

COURSE_KINDS = ("flat", "up", "down", "bumps", "maze")
STRUCTURES = ("single", "per_wheel")
CONTROLLERS = ("pid", "fuzzy_pid", "fuzzy_pid_mirrored", "pid_stiff")
GAIN_SETS = ("seed", "tuned")
RUN_SPEED_MM_S = 200
START_MS = 20
REST_MS = 500                # after the motion ends, before the final pose is read
METRICS = ("final_error_mm", "final_error_ticks", "heading_error_deg", "overshoot_pct",
           "settle_ms", "peak_pwm")
COMPLETED_ONLY = ("overshoot_pct", "settle_ms")


def course_seed(seed, index):
    return seed * 1000 + index


def course_plan(n, seed):
    """[(index, kind, course seed)] of the matrix's N courses."""
    return [(i, COURSE_KINDS[i % len(COURSE_KINDS)], course_seed(seed, i)) for i in range(n)]


_TERRAIN = {}
TERRAIN_COURSES_KEPT = 2      # run_matrix sends all of a course's runs to one worker in a row


def share_terrain(plant, key):
    """The plant's per-mm terrain cache, shared by the runs of one course in
    this process. Its entries are immutable tuples computed from the course
    and the (default) parameters alone, so a shared cache gives the same
    numbers; only the default parameters are ever shared."""
    cells = _TERRAIN.get(key)
    if cells is None:
        if len(_TERRAIN) >= TERRAIN_COURSES_KEPT:
            _TERRAIN.pop(next(iter(_TERRAIN)))
        _TERRAIN[key] = plant._cells
    else:
        plant._cells = cells


def build_gains(base, controller):
    """base: (forward (kp, ki, kd), steering (kp, ki, kd)) floats per tick."""
    forward, steering = base
    fuzzy = seed_tuning("forward")
    scales = FuzzyTuning.around(forward, SEED_ERROR_MAX_TICKS, SEED_ERROR_STEP_MAX_TICKS).scales
    gains = config.gains_from_float(forward, steering, controller in ("fuzzy_pid",
                                                                      "fuzzy_pid_mirrored"),
                                    fuzzy.ke, fuzzy.kec, scales)
    if controller == "pid_stiff":
        wire = list(gains.to_wire())
        scales_q16 = wire[9:12]
        for at in (0, 3):
            for g in range(3):
                wire[at + g] = tuned_range_q16(wire[at + g], scales_q16[g], g)[1]
        gains = config.Gains(*wire)
    return gains


def gains_floats(gains):
    w = gains.to_wire()
    return {"forward": [w[i] / 65536.0 for i in range(3)],
            "steering": [w[i] / 65536.0 for i in range(3, 6)], "fuzzy": bool(w[6])}


class Configuration:
    def __init__(self, structure, controller, gain_set, gains, label=None):
        self.structure = structure
        self.controller = controller
        self.gain_set = gain_set
        self.gains = gains
        self.label = label or f"{structure}/{controller}/{gain_set}"

    def settings(self):
        system = build_seed_system(mirror_dkp=True) \
            if self.controller == "fuzzy_pid_mirrored" else None
        return config.DriveSettings(loop_structure=config.structure_by_name(self.structure),
                                    fuzzy_system=system)

    def describe(self):
        return {"structure": self.structure, "controller": self.controller,
                "gains": self.gain_set, "gain_values": gains_floats(self.gains)}


def seed_base():
    return (tuple(g / 65536.0 for g in config.SEED_GAINS.to_wire()[0:3]),
            tuple(g / 65536.0 for g in config.SEED_GAINS.to_wire()[3:6]))


def default_configuration():
    s = config.DriveSettings()
    return Configuration(config.STRUCTURE_NAMES[s.loop_structure],
                         "fuzzy_pid" if config.DEFAULT_GAINS.fuzzy else "pid", "default",
                         config.DEFAULT_GAINS, "default")


def matrix_configurations(tuned):
    configs = []
    bases = {"seed": seed_base(), "tuned": tuned}
    for structure in STRUCTURES:
        for controller in CONTROLLERS:
            for gain_set in GAIN_SETS:
                configs.append(Configuration(structure, controller, gain_set,
                                             build_gains(bases[gain_set], controller)))
    return configs


def run_course(configuration, kind, cseed, speed_mm_s=RUN_SPEED_MM_S, settings=None):
    """One run (see the module docstring); returns its metrics."""
    course = make_course(kind, cseed)
    settings = settings or configuration.settings()
    twin = tune.make_twin(course, cseed, settings, configuration.gains)
    share_terrain(twin.plant, (kind, cseed))
    brain = twin.brain.robot.brain
    twin.run_ms(START_MS)
    distance = int(round(course.length_mm))
    brain.start_move(distance, speed_mm_s)
    rec = {"peak": 0, "max_mean": 0.0, "ref_done_ms": None}

    def on_tick(tw):
        p = abs(brain.left_pwm)
        q = abs(brain.right_pwm)
        if p > rec["peak"]:
            rec["peak"] = p
        if q > rec["peak"]:
            rec["peak"] = q
        if brain.state == STATE_MOVING:
            mean = (brain.left_sign * (brain.last_left - brain.start_left)
                    + brain.right_sign * (brain.last_right - brain.start_right)) / 2.0
            if mean > rec["max_mean"]:
                rec["max_mean"] = mean
            if rec["ref_done_ms"] is None and brain.profile.done:
                rec["ref_done_ms"] = tw.now_ms

    timeout = int(1000 * distance / speed_mm_s) + 20000
    run_lockstep(twin, on_tick, lambda: brain.state != STATE_MOVING, timeout)
    state = brain.state
    run_lockstep(twin, lambda tw: None, lambda: False, REST_MS)   # the robot comes to rest
    return run_metrics(twin, kind, cseed, distance, state, brain.target_ticks,
                       brain.last_left - brain.start_left, brain.last_right - brain.start_right,
                       rec)


def run_metrics(twin, kind, cseed, distance, state, target, left, right, rec):
    """A run's metrics (the module docstring's), the robot at rest: the
    plant's truth, the brain's end state, target and wheels' progress in
    ticks, and what the run's on_tick recorded (rec: peak, max_mean,
    ref_done_ms)."""
    plant = twin.plant
    disconnected = state == STATE_DISCONNECTED
    out = {"course": kind, "course_seed": cseed, "disconnected": disconnected,
           "final_error_mm": math.hypot(plant.path_mm - distance, plant.y_mm),
           "final_error_ticks": max(abs(target - left), abs(target - right)),
           "heading_error_deg": abs(math.degrees(plant.heading_rad)),
           "overshoot_pct": None, "settle_ms": None, "peak_pwm": rec["peak"],
           "timed_out": state == STATE_MOVING, "sim_ms": twin.now_ms}
    if not disconnected and rec["ref_done_ms"] is not None:
        out["overshoot_pct"] = max(0.0, rec["max_mean"] - target) * 100.0 / target
        out["settle_ms"] = twin.now_ms - rec["ref_done_ms"]
    return out


def run_lockstep(twin, on_tick, done, timeout_ms):
    """Twin.run_until's lockstep (brain first, then 1 ms of plant), with the
    brain slot's per-millisecond UART work skipped: no bytes flow in a matrix
    run and the robot's watchdog and telemetry are off, so Robot.tick does
    nothing but run the brain when its control period is due. The brain
    therefore sees the same encoder counts at the same times as in
    Twin.run_ms (test_compare checks the two agree)."""
    robot = twin.brain.robot
    if robot.watchdog_armed or robot.telemetry_rate_hz or twin.brain.rx_pending:
        raise ValueError("run_lockstep needs a robot with no link traffic")
    plant = twin.plant
    brain = robot.brain
    step = plant.step
    tick = robot.tick
    now = twin.now_ms
    end = now + timeout_ms
    while now < end:
        if now - robot.next_control_ms >= 0:
            tick(now, plant.left_ticks, plant.right_ticks)
            twin.now_ms = now
            on_tick(twin)
            if done():
                break
        step(brain.left_pwm, brain.right_pwm)
        now += 1
    twin.now_ms = now


def _stats(runs):
    out = {}
    for name in METRICS:
        values = [r[name] for r in runs if r[name] is not None]
        out[name] = {"mean": sum(values) / len(values) if values else None,
                     "worst": max(values) if values else None}
    return out


def summarise(configuration, runs):
    out = configuration.describe()
    out["runs"] = len(runs)
    out["disconnects"] = sum(1 for r in runs if r["disconnected"])
    out["disconnect_rate"] = out["disconnects"] / len(runs) if runs else 0.0
    out["timeouts"] = sum(1 for r in runs if r["timed_out"])
    out.update(_stats(runs))
    per = {}
    for kind in COURSE_KINDS:
        sub = [r for r in runs if r["course"] == kind]
        if sub:
            entry = {"courses": len(sub), "disconnects": sum(1 for r in sub if r["disconnected"])}
            entry.update(_stats(sub))
            per[kind] = entry
    out["per_course"] = per
    return out


def _work(task):
    index, configuration, kind, cseed, speed = task
    return index, kind, run_course(configuration, kind, cseed, speed)


class Progress:
    def __init__(self, total, stream=sys.stderr, enabled=True):
        self.total = total
        self.done = 0
        self.stream = stream
        self.enabled = enabled
        self.t0 = time.time()

    def step(self):
        self.done += 1
        if self.enabled and (self.done == self.total or self.done % 10 == 0):
            width = 30
            fill = int(width * self.done / self.total)
            self.stream.write("\rcompare [%s%s] %d/%d %.0fs" % (
                "#" * fill, "." * (width - fill), self.done, self.total, time.time() - self.t0))
            if self.done == self.total:
                self.stream.write("\n")
            self.stream.flush()


def run_courses(configurations, plan, work, extra, jobs, progress):
    """Every configuration on every course of plan: work((index, configuration,
    kind, course_seed) + extra) -> (index, kind, run). Returns each
    configuration's runs in course order, from jobs processes."""
    # Course-major, one course's runs per chunk: the terrain cache then serves them all.
    tasks = [(ci, c, kind, cseed) + tuple(extra) for _, kind, cseed in plan
             for ci, c in enumerate(configurations)]
    results = [[] for _ in configurations]
    bar = Progress(len(tasks), enabled=progress)
    if jobs > 1:
        ctx = multiprocessing.get_context("fork" if sys.platform != "win32" else "spawn")
        with ctx.Pool(jobs) as pool:
            for index, kind, run in pool.imap_unordered(work, tasks,
                                                        chunksize=len(configurations)):
                results[index].append(run)
                bar.step()
    else:
        for task in tasks:
            index, kind, run = work(task)
            results[index].append(run)
            bar.step()
    order = {cseed: i for i, _, cseed in plan}
    for runs in results:
        runs.sort(key=lambda r: order[r["course_seed"]])
    return results


def run_matrix(n=100, seed=0, jobs=1, configurations=None, include_default=True, tuned=None,
               speed_mm_s=RUN_SPEED_MM_S, progress=True):
    """The matrix: {"courses", "seed", "runs": [...], "default": {...}} (the issue's JSON)."""
    if configurations is None:
        tuned = tuned or tune.tuned_gains()
        configurations = matrix_configurations(tuned)
    configurations = list(configurations)
    if include_default:
        configurations.append(default_configuration())
    results = run_courses(configurations, course_plan(n, seed), _work, (speed_mm_s,), jobs,
                          progress)
    summaries = [summarise(c, runs) for c, runs in zip(configurations, results)]
    out = {"courses": n, "seed": seed, "speed_mm_s": speed_mm_s,
           "course_kinds": list(COURSE_KINDS)}
    if include_default:
        out["runs"] = summaries[:-1]
        out["default"] = summaries[-1]
    else:
        out["runs"] = summaries
    if tuned is not None:
        out["tuned_gains"] = {"forward": list(tuned[0]), "steering": list(tuned[1]),
                              "method": "four_step on flat, per_wheel"}
    return out


def format_table(result):
    lines = ["| structure | controller | gains | disconnects | final error mm (mean / worst)"
             " | final error ticks (mean / worst) | heading deg (mean / worst) | overshoot % "
             "(mean / worst) | settle ms (mean) | peak PWM (worst) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    rows = list(result["runs"]) + ([result["default"]] if "default" in result else [])
    for r in rows:
        lines.append("| %s | %s | %s | %d / %d | %s / %s | %s / %s | %s / %s | %s / %s | %s | %s |" % (
            r["structure"], r["controller"], r["gains"], r["disconnects"], r["runs"],
            _f(r["final_error_mm"]["mean"]), _f(r["final_error_mm"]["worst"]),
            _f(r["final_error_ticks"]["mean"]), _f(r["final_error_ticks"]["worst"], 0),
            _f(r["heading_error_deg"]["mean"], 2), _f(r["heading_error_deg"]["worst"], 2),
            _f(r["overshoot_pct"]["mean"], 2), _f(r["overshoot_pct"]["worst"], 2),
            _f(r["settle_ms"]["mean"], 0), _f(r["peak_pwm"]["worst"], 0)))
    return "\n".join(lines)


def format_per_course(result):
    kinds = result.get("course_kinds", COURSE_KINDS)
    lines = ["| structure | controller | gains | " + " | ".join(kinds) + " |",
             "|---|---|---|" + "---|" * len(kinds)]
    rows = list(result["runs"]) + ([result["default"]] if "default" in result else [])
    for r in rows:
        cells = []
        for kind in kinds:
            p = r["per_course"].get(kind)
            cells.append("-" if p is None else "%d/%d" % (p["disconnects"], p["courses"]))
        lines.append("| %s | %s | %s | %s |" % (r["structure"], r["controller"], r["gains"],
                                                " | ".join(cells)))
    return "\n".join(lines)


def _f(x, digits=1):
    return "-" if x is None else ("%.*f" % (digits, x))
