"""Replays one scenario of tests/vectors/drive_ticks.json through DriveBrain.

MicroPython-compatible on purpose: CPython's test imports it, and the
micropython binary runs the very same function (tests/test_drive_vectors.py).
A scenario is a brain configuration, commands at given control ticks, and per
control tick the inputs (now_ms, left_ticks, right_ticks) with the outputs
expected after the tick: [state, left_pwm, right_pwm, x_mm, y_mm, heading_mdeg].
"""
from shared.drive import config
from shared.drive.brain import DriveBrain


def make_brain(scenario):
    settings = config.DriveSettings()
    for name in scenario["settings"]:
        setattr(settings, name, scenario["settings"][name])
    if scenario.get("mirror_dkp"):
        from shared.fuzzy_pid_rules import build_seed_system
        settings.fuzzy_system = build_seed_system(True)
    return DriveBrain(settings, config.DriveParams.from_wire(scenario["params"]),
                      config.Gains.from_wire(scenario["gains"]))


def apply(brain, event):
    call = event[1]
    args = event[2:]
    if call == "move":
        brain.start_move(args[0], args[1])
    elif call == "turn":
        brain.start_turn(args[0], args[1])
    elif call == "setpoint":
        brain.start_setpoint(args[0], args[1])
    elif call == "open_loop":
        brain.start_open_loop(args[0], args[1], args[2], args[3])
    elif call == "gains":
        brain.set_gains(config.Gains.from_wire(args))
    elif call == "stop":
        brain.stop()
    elif call == "clear":
        brain.clear()
    else:
        raise ValueError("unknown call %r" % (call,))


def outputs(brain):
    return [brain.state, brain.left_pwm, brain.right_pwm, brain.x_mm(), brain.y_mm(),
            brain.heading_mdeg()]


def replay(scenario):
    """Returns None, or (tick index, expected, got) at the first mismatch."""
    brain = make_brain(scenario)
    events = scenario["events"]
    next_event = 0
    index = 0
    for row in scenario["ticks"]:
        while next_event < len(events) and events[next_event][0] == index:
            apply(brain, events[next_event])
            next_event += 1
        brain.tick(row[0], row[1], row[2])
        got = outputs(brain)
        if got != row[3:]:
            return index, row[3:], got
        index += 1
    return None
