"""Replays one case of tests/vectors/pid_fixed.json through PIDFixed.

MicroPython-compatible on purpose: CPython's test imports it, and the
micropython binary runs the very same function (tests/test_pid_micropython.py).
"""
from shared.pid import PIDFixed


def replay(case):
    """Returns None, or (step index, step, state) at the first mismatch."""
    c = case["config"]
    pid = PIDFixed(c["kp_q16"], c["ki_q16"], c["kd_q16"], c["out_min"], c["out_max"],
                   c["d_filter_alpha_q15"], c["reverse"])
    index = 0
    for step in case["steps"]:
        op = step[0]
        if op == "update":
            pid.update(step[1], step[2])
        elif op == "gains":
            pid.set_tunings(step[1], step[2], step[3], step[4])
        elif op == "manual":
            pid.set_manual(step[1])
        elif op == "auto":
            pid.set_auto(step[1], step[2])
        elif op == "reset":
            pid.reset(step[1])
        else:
            return index, step, "unknown op"
        state = [pid.output, pid.integral_q12, pid.delta_q4]
        if state != step[-3:]:
            return index, step, state
        index += 1
    return None
