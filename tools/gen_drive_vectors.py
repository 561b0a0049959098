#!/usr/bin/env python3
"""Writes tests/vectors/drive_ticks.json: golden tick traces of shared.drive.DriveBrain.

Each scenario runs the brain on the twin's plant (host/sim/) and records,
per control tick, the inputs (now_ms and the two encoder counts) and the
outputs (state, the two PWMs, the odometry). Replaying the inputs needs no
plant: CPython, MicroPython and the C++ firmware must give the same outputs
bit for bit (tests/drive_vector_replay.py).

    python tools/gen_drive_vectors.py          # rewrite the file
    python tools/gen_drive_vectors.py --check  # exit 1 if the file is stale
"""
import json
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
for path in (REPO_ROOT, REPO_ROOT / "tests"):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

from drive_vector_replay import apply, make_brain, outputs  # noqa: E402
from host.sim.brain_slot import PythonBrain  # noqa: E402
from host.sim.courses import make_course  # noqa: E402
from host.sim.params import load_params  # noqa: E402
from host.sim.twin import Twin  # noqa: E402
from shared.drive import config  # noqa: E402
from shared.drive.robot import Robot  # noqa: E402

VECTORS_PATH = REPO_ROOT / "tests" / "vectors" / "drive_ticks.json"
FORMAT_VERSION = 1
FUZZY = list(config.DEFAULT_GAINS.to_wire())
FUZZY[6] = 1
RETUNED = list(config.DEFAULT_GAINS.to_wire())
RETUNED[0] = RETUNED[0] * 3 // 2
SINGLE = {"loop_structure": config.STRUCTURE_SINGLE}

# name, course, seed, settings, gains, mirror ΔKp, held wheel,
# events [control tick, call, args...], control ticks to record
SCENARIOS = (
    ("move 500 mm, per_wheel, PID", "flat", 1, {}, None, False, None,
     [[0, "move", 500, 200]], 420),
    ("move back 300 mm, single loop", "flat", 2, SINGLE, None, False, None,
     [[0, "move", -300, 150]], 360),
    ("turn left 90 deg", "flat", 3, {}, None, False, None, [[0, "turn", 90, 90]], 260),
    ("goto RB: turn, then straight", "flat", 4, {}, None, False, None,
     [[0, "setpoint", 7, 200]], 560),
    ("fuzzy PID over hills", "hills", 5, {}, FUZZY, False, None, [[0, "move", 1500, 250]], 800),
    ("mirrored dKp fuzzy PID over bumps", "bumps", 6, {}, FUZZY, True, None,
     [[0, "move", 1200, 250]], 700),
    ("a held wheel disconnects", "flat", 7, SINGLE, None, False, "right",
     [[0, "move", 800, 200], [150, "clear"], [152, "turn", -45, 90]], 200),
    ("open loop, then stop; gains changed mid-motion", "flat", 8, {}, None, False, None,
     [[0, "open_loop", 120, -120, 300, 0], [40, "move", 400, 200], [90, "gains"] + RETUNED,
      [160, "stop"]], 200),
)


def record(name, course, seed, settings, gains, mirror, hold, events, ticks):
    scenario = {"name": name, "settings": settings, "mirror_dkp": mirror,
                "params": list(config.DEFAULT_PARAMS.to_wire()),
                "gains": list(gains or config.DEFAULT_GAINS.to_wire()), "events": events,
                "ticks": []}
    # The plant makes the encoder counts; a second brain, built as the
    # replayer builds it, records the outputs from those counts alone.
    brain = make_brain(scenario)
    twin = Twin(load_params(), make_course(course, seed), seed,
                PythonBrain(Robot(make_brain(scenario))))
    if hold:
        twin.plant.hold_wheel(hold)
    twin_brain = twin.brain.robot.brain
    twin.brain.robot.tick(0, 0, 0)  # zero the encoders, as the board does at boot
    twin.brain.robot.next_control_ms = 0
    index = 0
    next_event = 0
    while index < ticks:
        if twin.now_ms % config.CONTROL_PERIOD_MS == 0:
            while next_event < len(events) and events[next_event][0] == index:
                apply(twin_brain, events[next_event])
                apply(brain, events[next_event])
                next_event += 1
            left, right = twin.plant.left_ticks, twin.plant.right_ticks
            twin.run_ms(1)
            brain.tick(twin.now_ms - 1, left, right)
            got = outputs(brain)
            if got != outputs(twin_brain):
                raise SystemExit("the replaying brain disagrees with the twin's at %s tick %d"
                                 % (name, index))
            scenario["ticks"].append([twin.now_ms - 1, left, right] + got)
            index += 1
        else:
            twin.run_ms(1)
    return scenario


def build():
    return {"format": FORMAT_VERSION, "control_period_ms": config.CONTROL_PERIOD_MS,
            "scenarios": [record(*s) for s in SCENARIOS]}


def render(data):
    lines = ["{", ' "format": %d,' % data["format"],
             ' "control_period_ms": %d,' % data["control_period_ms"], ' "scenarios": [']
    for i, s in enumerate(data["scenarios"]):
        head = {k: s[k] for k in s if k != "ticks"}
        lines.append("  {" + json.dumps(head, sort_keys=True)[1:-1] + ', "ticks": [')
        rows = [json.dumps(row, separators=(",", ":")) for row in s["ticks"]]
        lines.append(",\n".join("   " + r for r in rows))
        lines.append("  ]}" + ("," if i + 1 < len(data["scenarios"]) else ""))
    lines += [" ]", "}"]
    return "\n".join(lines) + "\n"


def main(argv):
    text = render(build())
    if "--check" in argv:
        if not VECTORS_PATH.exists() or VECTORS_PATH.read_text() != text:
            print("stale: %s (run python tools/gen_drive_vectors.py)" % VECTORS_PATH.name)
            return 1
        return 0
    VECTORS_PATH.write_text(text)
    print("wrote", VECTORS_PATH.relative_to(REPO_ROOT))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
