#!/usr/bin/env python3
"""The inputs of the cycles benchmark (tools/uno_sim/bench/bench.cpp) as a C
header, from the golden vectors, and the hashes the AVR must reproduce.

    python3 tools/uno_sim/bench/bench_data.py OUT.h     (the Makefile's `bench` target)

Inputs, all in flash:
  * fuzzy-PID: every step of tests/vectors/fuzzy_pid_uno.json, one op letter
    and two operands a step (int16, with -32768 meaning "the next BIG value",
    an int32, so every case fits beside the code), and the configurations
    (gains, ke, kec, scales in Q16, fuzzy on or off) the cases start from or
    switch to;
  * frames: every golden frame's wire bytes (tests/vectors/protocol_frames.json),
    then every decoder stream (protocol_decoder.json);
  * control ticks: not in flash (the Robot alone nearly fills it), but a
    script the host streams into UART0 (tick_stream): for the Robot
    (firmware_arduino/alex/src/robot.h) over the golden drive scenarios
    (tests/vectors/drive_ticks.json), per scenario a power-on, HELLO, its
    gains, telemetry at 50 Hz, its commands as frames at their ticks, and a
    tick() every millisecond, as the sketch calls it, with the golden encoder
    counts (so a motion is running, on a plant that answers).
*_expected() give the hashes (h = h * 31 + v, mod 2**32) that bench.cpp
computes over the same integers: the golden vectors' own for the fuzzy-PID,
shared/'s decoder and shared/'s Robot (the reference the firmware ports) for
the others. host/firmware/cycles.py compares them. It imports only shared/
(pure Python), so make can run it with any python3.
"""
import json
import struct
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent.parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from shared.drive.robot import Robot  # noqa: E402
from shared.protocol import frame as fr  # noqa: E402
from shared.protocol import messages as m  # noqa: E402

VECTORS = REPO_ROOT / "tests" / "vectors"
FUZZY_VECTORS = VECTORS / "fuzzy_pid_uno.json"
FRAME_VECTORS = VECTORS / "protocol_frames.json"
DECODER_VECTORS = VECTORS / "protocol_decoder.json"
DRIVE_VECTORS = VECTORS / "drive_ticks.json"
# The scenarios the Robot can be put in over the link (the others change
# settings no command sets, or are studies the firmware does not carry).
TICK_SCENARIOS = ("move 500 mm, per_wheel, PID", "turn left 90 deg",
                  "goto RB: turn, then straight", "fuzzy PID over hills",
                  "open loop, then stop; gains changed mid-motion")
TX_ROOM = 64                    # free bytes in the TX ring the sketch reports
TELEMETRY_HZ = 50
TELEMETRY_START_MS = 5
SESSION_ID = 1
EVENT_COMMANDS = {"move": "MOVE", "turn": "TURN", "setpoint": "GOTO_SETPOINT",
                  "open_loop": "DRIVE_OPEN_LOOP", "gains": "SET_GAINS", "stop": "STOP",
                  "clear": "CLEAR"}
OPS = {"update": "U", "gains": "G", "configure": "F", "manual": "M", "auto": "A", "reset": "R"}
BIG = -32768


def mix(h, v):
    return (h * 31 + v) & 0xFFFFFFFF


def fuzzy_rows(data):
    """(op, a, b) per step, a 'K' row (pwm_limit, configuration) opening each
    case; and the configurations (kp, ki, kd, ke, kec, 3 scales, fuzzy; Q16)
    that 'K' and 'F' (configuration, bumpless) name."""
    rows = []
    configs = []
    for case in data["cases"]:
        c = case["config"]
        configs.append(c["gains_q16"] + [c["ke_q16"], c["kec_q16"]] + c["scales_q16"]
                       + [c["fuzzy"]])
        rows.append(("K", c["pwm_limit"], len(configs) - 1))
        for step in case["steps"]:
            op = OPS[step[0]]
            if op == "F":
                configs.append(list(step[1:10]))
                a, b = len(configs) - 1, 1 if step[10] else 0
            elif op in ("U", "A"):
                a, b = step[1], step[2]
            elif op == "G":
                a = (step[1] & 0xFFFF) | ((step[2] & 0xFFFF) << 16)
                b = (step[3] & 0xFFFF) | ((1 if step[4] else 0) << 16)
            else:
                a, b = step[1], 0
            rows.append((op, a, b))
    return rows, configs


def fuzzy_expected(data):
    """The hash of (output, integral, Kp, Ki, Kd) after every step of every case."""
    h = 0
    for case in data["cases"]:
        for step in case["steps"]:
            for value in step[-5:]:
                h = mix(h, value)
    return h


def tick_script():
    """The Robot's inputs, as the sketch gives them: ('P', now) power-on,
    ('B', now, bytes) received, ('T', now, left_ticks, right_ticks) a tick()
    call, one every millisecond (the brain runs on every 10th: a control
    tick), with the scenario's golden counts of the last 10 ms row."""
    scenarios = {s["name"]: s for s in json.loads(DRIVE_VECTORS.read_text())["scenarios"]}
    default_gains = list(Robot().brain.gains.to_wire())
    ops = []
    seq = [0]

    def frame(name, values):
        seq[0] = (seq[0] + 1) & 0xFF
        spec = m.BY_NAME[name]
        return bytes(fr.encode_frame(m.COMMAND, seq[0], spec.msg_id, spec.pack(values)))
    for name in TICK_SCENARIOS:
        scenario = scenarios[name]
        rows = scenario["ticks"]
        period_ms = rows[1][0] - rows[0][0]
        received = {0: [frame("HELLO", [SESSION_ID])]}
        if list(scenario["gains"]) != default_gains:
            received[0].append(frame("SET_GAINS", scenario["gains"]))
        # telemetry half-way between control ticks, as an independent rate would fall
        received.setdefault(TELEMETRY_START_MS, []).append(frame("SET_TELEMETRY", [TELEMETRY_HZ]))
        for index, kind, *values in scenario["events"]:
            if kind == "open_loop":
                values = values[:3]              # the 4th is the brain's now_ms
            received.setdefault(rows[index][0], []).append(frame(EVENT_COMMANDS[kind], values))
        ops.append(("P", 0))
        for now in range(rows[-1][0] + period_ms):
            for data in received.get(now, ()):
                ops.append(("B", now, data))
            row = rows[now // period_ms]
            ops.append(("T", now, row[1], row[2]))
    return ops


def tick_stream(ops):
    """The script as bench.cpp reads it from UART0: 'P' now16, 'B' now16 n8
    bytes, 'T' now16 left16 right16 (little-endian), 'N' (a tick one ms after
    the last, the same counts), then 'E'."""
    out = bytearray()
    last = None
    for op in ops:
        if op[0] == "T" and last is not None and op[1] == last[1] + 1 and op[2:] == last[2:]:
            out += b"N"
        elif op[0] == "P":
            out += b"P" + struct.pack("<H", op[1])
        elif op[0] == "B":
            out += b"B" + struct.pack("<HB", op[1], len(op[2])) + op[2]
        else:
            out += b"T" + struct.pack("<Hhh", op[1], op[2], op[3])
        last = op if op[0] == "T" else None
    return bytes(out + b"E")


def tick_trace(ops):
    """What the trace build (bench.cpp, BENCH_TICK_TRACE) writes for each step
    of the script with shared/'s Robot: one bytes object per step (none for a
    power-on)."""
    robot = Robot()
    out = []
    for op in ops:
        if op[0] == "P":
            robot.power_on(op[1])
            out.append(b"")
            continue
        if op[0] == "B":
            sent = bytes(robot.receive(op[2], op[1]) or b"")
        else:
            sent = bytes(robot.tick(op[1], op[2], op[3], TX_ROOM) or b"")
        step = bytes([0xEE, len(sent)]) + sent
        if op[0] == "T":
            step += bytes([0xDD, robot.left_pwm & 0xFF, robot.right_pwm & 0xFF, robot.state,
                           1 if robot.ticked else 0])
        out.append(step)
    return out


def tick_expected(ops):
    """The hash of every byte shared/'s Robot sends, and after each tick its
    PWMs, state and whether it ran the brain."""
    robot = Robot()
    h = 0
    for op in ops:
        if op[0] == "P":
            robot.power_on(op[1])
            continue
        if op[0] == "B":
            out = robot.receive(op[2], op[1])
        else:
            out = robot.tick(op[1], op[2], op[3], TX_ROOM)
        for b in bytes(out or b""):
            h = mix(h, b)
        if op[0] == "T":
            for v in (robot.left_pwm, robot.right_pwm, robot.state, 1 if robot.ticked else 0):
                h = mix(h, v)
    return h


def frame_stream():
    frames = json.loads(FRAME_VECTORS.read_text())["frames"]
    streams = json.loads(DECODER_VECTORS.read_text())["streams"]
    return (b"".join(bytes.fromhex(f["wire_hex"]) for f in frames)
            + b"".join(bytes.fromhex(s["stream_hex"]) for s in streams))


def c_array(ctype, name, values):
    body = ", ".join(values)
    return "static const %s %s[] PROGMEM = {%s};" % (ctype, name, body)


def header():
    data = json.loads(FUZZY_VECTORS.read_text())
    rows, configs = fuzzy_rows(data)
    small, big = [], []
    for _, a, b in rows:
        for value in (a, b):
            if -32767 <= value <= 32767:
                small.append(str(value))
            else:
                small.append("-32767 - 1")
                big.append("0x%08lxUL" % (value & 0xFFFFFFFF))
    stream = frame_stream()
    lines = [
        "// Generated by tools/uno_sim/bench/bench_data.py from tests/vectors/ -- do not edit.",
        "#include <avr/pgmspace.h>",
        "#include <stdint.h>",
        "static const uint16_t FUZZY_STEPS = %d;" % len(rows),
        c_array("uint8_t", "FUZZY_OPS", [str(ord(op)) for op, _, _ in rows]),
        c_array("int16_t", "FUZZY_AB", small),
        c_array("uint32_t", "FUZZY_BIG", big + ["0"]),
        "static const uint32_t FUZZY_CONFIGS[][9] PROGMEM = {%s};"
        % ", ".join("{%s}" % ", ".join("0x%08lxUL" % (v & 0xFFFFFFFF) for v in row)
                    for row in configs),
        "static const uint16_t STREAM_BYTES = %d;" % len(stream),
        c_array("uint8_t", "STREAM", [str(b) for b in stream]),
        "static const uint8_t TICK_ROOM = %d;" % TX_ROOM,
    ]
    return "\n".join(lines) + "\n"


def main(argv):
    if len(argv) != 1:
        sys.exit("usage: bench_data.py OUT.h")
    out = Path(argv[0])
    text = header()
    if not out.exists() or out.read_text() != text:
        out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
