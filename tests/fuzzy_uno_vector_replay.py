"""Replays tests/vectors/fuzzy_pid_uno.json through the Uno's integer path.

MicroPython-compatible on purpose: CPython's tests import it and the
micropython binary runs the very same functions (tests/test_fuzzy_pid_uno.py).
"""
from shared.fuzzy.uniform import UniformCentroid
from shared.fuzzy_pid_rules import build_seed_system
from shared.fuzzy_pid_uno import uno_controller


def replay_centroid(rows):
    """(rows checked, mismatches) of the closed-form centroid rows."""
    centroid = UniformCentroid(build_seed_system())
    out = [0, 0, 0]
    mismatches = 0
    for row in rows:
        centroid.evaluate_q12(row[0], row[1], out)
        if out[0] != row[2] or out[1] != row[3] or out[2] != row[4]:
            mismatches += 1
            print("MISMATCH centroid", row, out)
    return len(rows), mismatches


def replay_case(case):
    """None, or (step index, step, state) at the first mismatch."""
    c = case["config"]
    controller = uno_controller(c["pwm_limit"], c["gains_q16"], c["ke_q16"], c["kec_q16"],
                                c["scales_q16"], c["fuzzy"])
    index = 0
    for step in case["steps"]:
        op = step[0]
        if op == "update":
            controller.update(step[1], step[2])
        elif op == "gains":
            controller.set_gain_mantissas(step[1], step[2], step[3], step[4])
        elif op == "configure":
            controller.configure_q16(step[1:4], step[4], step[5], step[6:9], step[9], step[10])
        elif op == "manual":
            controller.set_manual(step[1])
        elif op == "auto":
            controller.set_auto(step[1], step[2])
        elif op == "reset":
            controller.reset(step[1])
        else:
            return index, step, "unknown op"
        state = [controller.output, controller.integral_q16] + list(controller.gains)
        if state != step[-5:]:
            return index, step, state
        index += 1
    return None
