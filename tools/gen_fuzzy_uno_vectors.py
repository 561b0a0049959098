#!/usr/bin/env python3
"""Writes tests/vectors/fuzzy_pid_uno.json: golden vectors of the Uno's
integer fuzzy-PID path (shared/fuzzy/uniform.py, shared/fuzzy_pid_uno.py).

    "centroid": [ye_q12, yec_q12, offset_dkp, offset_dki, offset_dkd] rows of
                the seed system's closed-form centroid (grid points, cell
                edges, the ends, and LCG-random positions);
    "cases":    runs of the controller (uno_controller(pwm_limit, gains_q16,
                ke_q16, kec_q16, scales_q16, fuzzy) from "config": the seed's axes,
                the brain's default gains, fuzzy on and off), one operation per
                step with the state after it:
        ["update", setpoint, measurement, output, integral_q16, kp_m, ki_m, kd_m]
        ["gains", kp_m, ki_m, kd_m, bumpless, output, integral_q16, kp_m, ki_m, kd_m]
        ["configure", kp_q16, ki_q16, kd_q16, ke_q16, kec_q16, kp_scale_q16,
                      ki_scale_q16, kd_scale_q16, fuzzy, bumpless, output, ...]
        ["manual", held, output, integral_q16, kp_m, ki_m, kd_m]
        ["auto", setpoint, measurement, output, integral_q16, kp_m, ki_m, kd_m]
        ["reset", measurement, output, integral_q16, kp_m, ki_m, kd_m]
CPython, MicroPython and the C++ port replay the same file. The inputs come
from an LCG, so the file depends only on this script and shared/.

    python tools/gen_fuzzy_uno_vectors.py          # rewrite the file
    python tools/gen_fuzzy_uno_vectors.py --check  # exit 1 if it is stale
"""
import json
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

sys.path.insert(0, str(REPO_ROOT / "tools"))
from gen_pid_vectors import Lcg  # noqa: E402  (the same LCG as the PID vectors)
from gen_pid_vectors import render as render_cases  # noqa: E402
from shared.fuzzy.uniform import UniformCentroid  # noqa: E402
from shared.fuzzy_pid_rules import build_seed_system  # noqa: E402
from shared.fixed import to_fixed  # noqa: E402
from shared.fuzzy_pid import SEED_ERROR_MAX_TICKS, SEED_ERROR_STEP_MAX_TICKS, FuzzyTuning, \
    seed_gains  # noqa: E402
from shared.fuzzy_pid_uno import tuning_q16, uno_controller  # noqa: E402

VECTORS_PATH = REPO_ROOT / "tests" / "vectors" / "fuzzy_pid_uno.json"
FORMAT_VERSION = 2
TOP_Q12 = 6 * 4096


def centroid_rows(rng):
    centroid = UniformCentroid(build_seed_system())
    out = [0, 0, 0]
    points = []
    for i in range(7):                       # the 49 grid points: one rule each
        for m in range(7):
            points.append((i * 4096, m * 4096))
    for ye in (0, 1, 2047, 2048, 2049, 4095, TOP_Q12 - 1, TOP_Q12):
        for yec in (0, 1, 2048, 12287, 12288, 12289, TOP_Q12 - 1, TOP_Q12):
            points.append((ye, yec))
    points.append((-5000, 40000))            # clamped to the ends
    while len(points) < 400:
        points.append((rng.between(0, TOP_Q12), rng.between(0, TOP_Q12)))
    rows = []
    for ye, yec in points:
        centroid.evaluate_q12(ye, yec, out)
        rows.append([ye, yec] + out)
    return rows


def wire_config(base_gains, pwm_limit, fuzzy=True):
    """The wire's values for base gains (floats per tick) with the seed's
    fuzzy tuning around them (FuzzyTuning.around)."""
    tuning = FuzzyTuning.around(base_gains, SEED_ERROR_MAX_TICKS, SEED_ERROR_STEP_MAX_TICKS)
    ke_q16, kec_q16, scales_q16 = tuning_q16(tuning)
    return {"pwm_limit": pwm_limit, "gains_q16": [to_fixed(g, 16) for g in base_gains],
            "ke_q16": ke_q16, "kec_q16": kec_q16, "scales_q16": list(scales_q16),
            "fuzzy": 1 if fuzzy else 0}


def seed_config(axis, pwm_limit, fuzzy=True):
    return wire_config(seed_gains(axis), pwm_limit, fuzzy)


class Recorder:
    def __init__(self, name, config):
        c = config
        self.controller = uno_controller(c["pwm_limit"], c["gains_q16"], c["ke_q16"],
                                         c["kec_q16"], c["scales_q16"], c["fuzzy"])
        self.case = {"name": name, "config": config, "steps": []}

    def _state(self):
        c = self.controller
        return [c.output, c.integral_q16] + list(c.gains)

    def update(self, setpoint, measurement):
        self.controller.update(setpoint, measurement)
        self.case["steps"].append(["update", setpoint, measurement] + self._state())

    def gains(self, kp_m, ki_m, kd_m, bumpless):
        self.controller.set_gain_mantissas(kp_m, ki_m, kd_m, bumpless)
        self.case["steps"].append(["gains", kp_m, ki_m, kd_m, bumpless] + self._state())

    def configure(self, gains_q16, ke_q16, kec_q16, scales_q16, fuzzy, bumpless):
        self.controller.configure_q16(gains_q16, ke_q16, kec_q16, scales_q16, fuzzy, bumpless)
        self.case["steps"].append(["configure"] + list(gains_q16) + [ke_q16, kec_q16]
                                  + list(scales_q16) + [fuzzy, bumpless] + self._state())

    def manual(self, held):
        self.controller.set_manual(held)
        self.case["steps"].append(["manual", held] + self._state())

    def auto(self, setpoint, measurement):
        self.controller.set_auto(setpoint, measurement)
        self.case["steps"].append(["auto", setpoint, measurement] + self._state())

    def reset(self, measurement):
        self.controller.reset(measurement)
        self.case["steps"].append(["reset", measurement] + self._state())


def track(recorder, rng, steps, target, plant_gain_q8, noise, measurement):
    """A crude first-order plant, so errors cover the sets and outputs saturate."""
    for _ in range(steps):
        recorder.update(target, measurement)
        measurement += (recorder.controller.output * plant_gain_q8) // 256
        measurement += rng.between(-noise, noise)
    return measurement


def build_vectors():
    rng = Lcg(20261217)
    cases = []

    forward = Recorder("seed-forward", seed_config("forward", 255))
    m = track(forward, rng, 150, 2000, 40, 3, 0)
    m = track(forward, rng, 100, -500, 40, 3, m)
    cases.append(forward.case)

    steering = Recorder("seed-steering", seed_config("steering", 255))
    m = track(steering, rng, 120, 300, 25, 4, 0)
    m = track(steering, rng, 80, -60, 25, 4, m)
    cases.append(steering.case)

    # Operator edits (bumpless and not), manual <-> auto, reset, saturation.
    operator = Recorder("forward-operator", seed_config("forward", 200))
    m = track(operator, rng, 40, 400, 30, 2, 0)
    operator.gains(20000, 12000, 20000, True)
    m = track(operator, rng, 40, 400, 30, 2, m)
    operator.gains(9000, 0, 9000, False)
    m = track(operator, rng, 20, -300, 30, 2, m)
    operator.manual(123)
    m = track(operator, rng, 10, -300, 30, 2, m)
    operator.auto(-300, m)
    m = track(operator, rng, 30, -300, 30, 2, m)
    operator.manual(-9999)
    operator.update(0, 100)
    operator.auto(0, 100)
    operator.gains(1, 32767, -5, True)        # clamped to the ranges
    operator.update(0, 100)
    operator.reset(-42)
    m = track(operator, rng, 20, 100, 30, 2, -42)
    cases.append(operator.case)

    # Random and extreme inputs: clamps of error, change and delta.
    for index, axis in enumerate(("forward", "steering")):
        extreme = Recorder("extremes-%s" % axis, seed_config(axis, 4095))
        for step in range(100):
            big = 1 << (29 if step % 3 == 0 else 14 if step % 3 == 1 else 7)
            extreme.update(rng.between(-big, big), rng.between(-big, big))
        cases.append(extreme.case)

    for index in range(3):
        axis = ("forward", "steering")[index % 2]
        random_case = Recorder("random-%d" % index, seed_config(axis, rng.between(50, 1000)))
        setpoint = 0
        measurement = 0
        for step in range(120):
            if step % 29 == 0:
                setpoint = rng.between(-300, 300)
            measurement += rng.between(-25, 25)
            random_case.update(setpoint, measurement)
        cases.append(random_case.case)

    # The brain's default gains (shared/drive/config.py), PID alone and fuzzy,
    # and the fuzzy layer switched on and off mid-run, bumpless and not.
    default = (12.0, 0.25, 4.0)
    pid = Recorder("default-pid", wire_config(default, 255, fuzzy=False))
    m = track(pid, rng, 120, 1500, 30, 2, 0)
    m = track(pid, rng, 60, 1200, 30, 2, m)
    cases.append(pid.case)
    switching = Recorder("default-switching", wire_config(default, 255, fuzzy=True))
    c = switching.case["config"]
    m = track(switching, rng, 50, 800, 30, 2, 0)
    switching.configure(c["gains_q16"], c["ke_q16"], c["kec_q16"], c["scales_q16"], 0, True)
    m = track(switching, rng, 30, 800, 30, 2, m)
    switching.configure([6 << 16, 1 << 12, 2 << 16], c["ke_q16"], c["kec_q16"],
                        c["scales_q16"], 1, True)
    m = track(switching, rng, 30, 600, 30, 2, m)
    switching.configure([20 << 16, 0, 8 << 16], 524272, 8, [1 << 22, (1 << 15) - 1, 1 << 20], 1, False)
    m = track(switching, rng, 30, -200, 30, 2, m)
    cases.append(switching.case)

    return {"format": FORMAT_VERSION, "generator": "tools/gen_fuzzy_uno_vectors.py",
            "module": "shared/fuzzy_pid_uno.py FuzzyPIDUno, shared/pid_uno.py, "
                      "shared/fuzzy/uniform.py",
            "centroid": centroid_rows(rng), "cases": cases}


def render(vectors):
    """gen_pid_vectors' layout (one step per line, so a diff shows which steps
    changed), with the centroid rows, one per line, before the cases."""
    text = render_cases(vectors)
    rows = vectors["centroid"]
    block = ['"centroid": [']
    for i, row in enumerate(rows):
        block.append(json.dumps(row) + ("," if i + 1 < len(rows) else ""))
    block.append("],")
    marker = '"cases": [\n'
    return text.replace(marker, "\n".join(block) + "\n" + marker, 1)


def main(argv):
    text = render(build_vectors())
    if "--check" in argv:
        if not VECTORS_PATH.exists() or VECTORS_PATH.read_text() != text:
            print("%s is stale: run python tools/gen_fuzzy_uno_vectors.py" % VECTORS_PATH)
            return 1
        print("%s is up to date" % VECTORS_PATH)
        return 0
    VECTORS_PATH.parent.mkdir(parents=True, exist_ok=True)
    VECTORS_PATH.write_text(text)
    print("wrote %s" % VECTORS_PATH)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
