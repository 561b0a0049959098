#!/usr/bin/env python3
"""Writes tests/vectors/pid_fixed.json: golden vectors for shared.pid.PIDFixed.

Each case is a PIDFixed configuration and a list of operations with the
state expected after each one. CPython, MicroPython and the C++ firmware must
all replay them bit-identically. The inputs come from a small LCG (not the
random module), so the file depends only on this script and shared/pid.py.

    python tools/gen_pid_vectors.py          # rewrite the file
    python tools/gen_pid_vectors.py --check  # exit 1 if the file is stale

Operations (one JSON array per step):
    ["update", setpoint, measurement, output, integral_q12, delta_q4]
    ["gains", kp_q16, ki_q16, kd_q16, bumpless, output, integral_q12, delta_q4]
    ["manual", output_held, output, integral_q12, delta_q4]
    ["auto", setpoint, measurement, output, integral_q12, delta_q4]
    ["reset", measurement, output, integral_q12, delta_q4]
"""
import json
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from shared.fixed import ONE_Q15, to_fixed  # noqa: E402
from shared.pid import PIDFixed  # noqa: E402

VECTORS_PATH = REPO_ROOT / "tests" / "vectors" / "pid_fixed.json"
FORMAT_VERSION = 1


class Lcg:
    """Numerical Recipes' 32-bit LCG: reproducible everywhere."""

    def __init__(self, seed):
        self.state = seed & 0xFFFFFFFF

    def below(self, n):
        self.state = (1664525 * self.state + 1013904223) & 0xFFFFFFFF
        return (self.state >> 8) % n

    def between(self, low, high):
        return low + self.below(high - low + 1)


def _state(pid):
    return [pid.output, pid.integral_q12, pid.delta_q4]


class Recorder:
    def __init__(self, name, config):
        self.pid = PIDFixed(config["kp_q16"], config["ki_q16"], config["kd_q16"],
                            config["out_min"], config["out_max"],
                            config["d_filter_alpha_q15"], config["reverse"])
        self.case = {"name": name, "config": config, "steps": []}

    def update(self, setpoint, measurement):
        self.pid.update(setpoint, measurement)
        self.case["steps"].append(["update", setpoint, measurement] + _state(self.pid))

    def gains(self, kp_q16, ki_q16, kd_q16, bumpless=False):
        self.pid.set_tunings(kp_q16, ki_q16, kd_q16, bumpless)
        self.case["steps"].append(["gains", kp_q16, ki_q16, kd_q16, bumpless] + _state(self.pid))

    def manual(self, output):
        self.pid.set_manual(output)
        self.case["steps"].append(["manual", output] + _state(self.pid))

    def auto(self, setpoint, measurement):
        self.pid.set_auto(setpoint, measurement)
        self.case["steps"].append(["auto", setpoint, measurement] + _state(self.pid))

    def reset(self, measurement):
        self.pid.reset(measurement)
        self.case["steps"].append(["reset", measurement] + _state(self.pid))


def _config(kp_q16, ki_q16, kd_q16, out_min, out_max, alpha_q15=ONE_Q15, reverse=False):
    return {"kp_q16": kp_q16, "ki_q16": ki_q16, "kd_q16": kd_q16, "out_min": out_min,
            "out_max": out_max, "d_filter_alpha_q15": alpha_q15, "reverse": reverse}


def _track(recorder, rng, steps, target, plant_gain_q12, noise):
    """A crude first-order plant around the controller, so outputs and errors
    cover both the linear range and saturation."""
    measurement = recorder.pid.last_measurement
    for _ in range(steps):
        recorder.update(target, measurement)
        measurement += (recorder.pid.output * plant_gain_q12) // 256 + rng.between(-noise, noise)


def build_vectors():
    rng = Lcg(20261212)
    cases = []

    # The seed's forward controller (Tab 2-3: Kp 8, Ki 0.001, Kd 1 per loop) on ticks.
    seed_forward = Recorder("seed-forward", _config(
        to_fixed(8, 16), to_fixed(0.001, 16), to_fixed(1, 16), -255, 255))
    _track(seed_forward, rng, 150, 2000, 40, 3)
    _track(seed_forward, rng, 100, -500, 40, 3)
    cases.append(seed_forward.case)

    # The seed's steering controller (Kp 20, Ki 0, Kd 1.35), with a derivative filter.
    seed_steering = Recorder("seed-steering-filtered", _config(
        to_fixed(20, 16), 0, to_fixed(1.35, 16), -255, 255, to_fixed(0.25, 15)))
    _track(seed_steering, rng, 200, 300, 25, 4)
    cases.append(seed_steering.case)

    # Long saturation, then the error changes sign (anti-windup).
    windup = Recorder("windup-recovery", _config(
        to_fixed(0.01, 16), to_fixed(0.002, 16), 0, -100, 100))
    for _ in range(120):
        windup.update(3000, 0)
    for _ in range(40):
        windup.update(-3000, 0)
    cases.append(windup.case)

    # Gains changing every step, as the fuzzy-PID drives them, large and small.
    fuzzy = Recorder("gains-every-step", _config(
        to_fixed(3, 16), to_fixed(0.01, 16), to_fixed(0.5, 16), -1023, 1023,
        to_fixed(0.5, 15)))
    measurement = 0
    for step in range(200):
        fuzzy.gains(rng.between(0, 40 << 16), rng.between(0, 1 << 13),
                    rng.between(0, 8 << 16), False)
        fuzzy.update(rng.between(-3000, 3000) if step % 50 == 0 else 1500, measurement)
        measurement += rng.between(-40, 60)
    cases.append(fuzzy.case)

    # Operator edits (bumpless) and manual <-> auto transfers, reverse acting.
    operator = Recorder("operator-bumpless-reverse", _config(
        to_fixed(2, 16), to_fixed(0.05, 16), to_fixed(0.2, 16), -400, 300,
        to_fixed(0.125, 15), True))
    _track(operator, rng, 60, -800, -20, 2)
    operator.gains(to_fixed(5, 16), to_fixed(0.1, 16), to_fixed(0.4, 16), True)
    _track(operator, rng, 40, -800, -20, 2)
    operator.manual(123)
    _track(operator, rng, 20, -800, -20, 2)
    operator.auto(-800, operator.pid.last_measurement)
    _track(operator, rng, 40, -600, -20, 2)
    operator.manual(-9999)
    operator.update(0, 100)
    operator.auto(0, 100)
    operator.update(0, 100)
    operator.reset(-42)
    _track(operator, rng, 20, 100, -20, 2)
    cases.append(operator.case)

    # Extremes: the largest gains and inputs, saturation of error, delta and terms.
    extremes = Recorder("extremes", _config(
        (1 << 29) - 1, (1 << 29) - 1, (1 << 29) - 1, -(1 << 16), 1 << 16, 1))
    for _ in range(60):
        extremes.update(rng.between(-(1 << 29), 1 << 29), rng.between(-(1 << 29), 1 << 29))
    extremes.gains(-(1 << 29), 1, (1 << 16) + 1, True)
    for _ in range(40):
        extremes.update(rng.between(-(1 << 15), 1 << 15), rng.between(-(1 << 12), 1 << 12))
    cases.append(extremes.case)

    # Random configurations with random inputs.
    for index in range(4):
        limit = rng.between(100, 5000)
        random_case = Recorder("random-%d" % index, _config(
            rng.between(0, 50 << 16), rng.between(0, 1 << 15), rng.between(0, 20 << 16),
            -limit, rng.between(1, 5000), rng.between(1, ONE_Q15), bool(rng.below(2))))
        setpoint = 0
        measurement = 0
        for step in range(150):
            if step % 37 == 0:
                setpoint = rng.between(-20000, 20000)
            measurement += rng.between(-1500, 1500)
            random_case.update(setpoint, measurement)
        cases.append(random_case.case)

    return {"format": FORMAT_VERSION, "generator": "tools/gen_pid_vectors.py",
            "module": "shared/pid.py PIDFixed", "cases": cases}


def render(vectors):
    """JSON with one step per line, so a diff shows which steps changed."""
    lines = ["{", '"format": %d,' % vectors["format"],
             '"generator": %s,' % json.dumps(vectors["generator"]),
             '"module": %s,' % json.dumps(vectors["module"]), '"cases": [']
    for case_index, case in enumerate(vectors["cases"]):
        lines.append('{"name": %s, "config": %s, "steps": ['
                     % (json.dumps(case["name"]), json.dumps(case["config"], sort_keys=True)))
        steps = case["steps"]
        for step_index, step in enumerate(steps):
            lines.append(json.dumps(step) + ("," if step_index + 1 < len(steps) else ""))
        lines.append("]}" + ("," if case_index + 1 < len(vectors["cases"]) else ""))
    lines.append("]}")
    return "\n".join(lines) + "\n"


def main(argv):
    vectors = build_vectors()
    text = render(vectors)
    if "--check" in argv:
        if not VECTORS_PATH.exists() or VECTORS_PATH.read_text() != text:
            print("%s is stale: run python tools/gen_pid_vectors.py" % VECTORS_PATH)
            return 1
        print("%s is up to date" % VECTORS_PATH)
        return 0
    VECTORS_PATH.parent.mkdir(parents=True, exist_ok=True)
    VECTORS_PATH.write_text(text)
    print("wrote %s (%d cases, %d steps)" % (
        VECTORS_PATH, len(vectors["cases"]), sum(len(c["steps"]) for c in vectors["cases"])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
