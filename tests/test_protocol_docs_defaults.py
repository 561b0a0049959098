"""docs/protocol.md's defaults and setpoint plans are the robot's (shared/drive;
issue 11: a client writer had to guess them)."""
import re

from conftest import REPO_ROOT
from shared.drive import config
from shared.drive.robot import Robot
from shared.protocol import messages as m
from unit_plant import UnitPlant

DOC = (REPO_ROOT / "docs" / "protocol.md").read_text()


def table_rows(first_header):
    start = DOC.index(first_header)
    rows = []
    for line in DOC[start:].splitlines()[2:]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return rows


def test_the_gain_defaults_are_the_responders():
    rows = table_rows("| GAINS field | default | meaning |")
    documented = dict((name, int(value)) for name, value, _ in rows)
    assert documented == dict(zip(m.BY_NAME["SET_GAINS"].field_names, config.DEFAULT_GAINS.to_wire()))


def test_the_parameter_defaults_are_the_responders():
    rows = table_rows("| PARAMS field | default |")
    documented = dict((name, int(value.split()[0])) for name, value in rows)
    assert documented == dict(zip(m.BY_NAME["SET_PARAMS"].field_names, config.DEFAULT_PARAMS.to_wire()))


def test_the_setpoint_plans_are_the_responders():
    rows = table_rows("| index | setpoint | turn (deg, + = left) | then straight (mm) |")
    assert [r[1] for r in rows] == list(m.SETPOINTS)
    plans = [(int(re.match(r"-?\d+", r[2]).group()), int(r[3])) for r in rows]
    assert plans == [tuple(p) for p in config.SETPOINT_PLANS]
    assert "%d mm" % config.SETPOINT_GRID_MM in DOC


def test_the_dead_decoded_length_check_is_gone_from_the_reject_table():
    assert "| fewer than 4 decoded bytes |" not in DOC


def run(commands):
    """Feeds (name, values, control ticks after) to a fresh robot on the unit
    plant; returns the replies. Between commands a present host's PING
    every 100 ms feeds the link watchdog (its replies are not returned)."""
    from shared.protocol import frame as framing
    responder = Robot(boot_ms=0)
    plant = UnitPlant()
    decoder = framing.FrameDecoder()
    now = [0]
    replies, telemetry = [], []
    for seq, (name, values, ticks) in enumerate(commands, 1):
        spec = m.BY_NAME[name]
        out = responder.receive(b"\x00" + framing.encode_frame(m.COMMAND, seq, spec.msg_id,
                                                               spec.pack(values)), now[0])
        for f in decoder.feed(out):
            reply_spec = m.BY_ID[f.msg_id]
            replies.append((reply_spec.name, dict(zip(reply_spec.field_names,
                                                      reply_spec.unpack(f.payload)))))
        for _ in range(ticks * 10):
            if now[0] % 100 == 99:
                responder.receive(framing.encode_frame(m.COMMAND, 0, m.BY_NAME["PING"].msg_id),
                                  now[0])
            now[0] += 1
            plant.step(responder.left_pwm, responder.right_pwm, 1)
            for f in decoder.feed(bytes(responder.tick(now[0], plant.left_ticks,
                                                      plant.right_ticks))):
                telemetry.append(f.seq)
    return replies, telemetry, responder


def test_what_the_doc_now_says_about_the_responder_holds():
    replies, telemetry, responder = run([
        ("HELLO", (5,), 0), ("SET_TELEMETRY", (10,), 20),
        ("MOVE", (0, 100), 1), ("GET_STATUS", (), 0),          # MOVE 0: IDLE at the next step
        ("TURN", (360, 720), 300), ("GET_STATUS", (), 0),      # heading is not wrapped
        ("CLEAR", (), 0), ("GET_STATUS", (), 0),                # frames_ok 1, rate kept
        ("MOVE", (6000, 5), 0),                                 # both out of range: detail 0
        ("HELLO", (0,), 0),                                     # refused
        ("HEARTBEAT", (5, 1000), 0), ("MOVE", (1000, 100), 0),
        ("HELLO", (9,), 0),                                     # another host's: motion goes on
        ("HEARTBEAT", (5, 1000), 0),                            # the first host: no session
        ("DRIVE_OPEN_LOOP", (100, 100, 0), 0), ("STOP", (), 0),
        ("DRIVE_OPEN_LOOP", (100, 100, 0), 0), ("CLEAR", (), 0)])
    assert telemetry[0] == 0
    names = [r[0] for r in replies]
    assert names[2] == "ACK" and replies[3][1]["state"] == m.STATE_IDLE
    assert 355000 < replies[5][1]["heading_mdeg"] < 365000
    assert replies[7][1]["frames_ok"] == 1 and replies[7][1]["telemetry_rate_hz"] == 10
    assert replies[8][0] == "NACK" and replies[8][1]["error"] == m.ERR_OUT_OF_RANGE
    assert replies[8][1]["detail"] == 0
    assert replies[9][0] == "NACK" and replies[9][1]["detail"] == 0
    assert replies[12][0] == "VERSION" and responder.watchdog_ms == 1000
    assert replies[13][1]["error"] == m.ERR_SESSION_TAKEN
    assert replies[13][1]["state"] == m.STATE_MOVING      # the HELLO did not stop the move
    assert replies[17][1]["error"] == m.ERR_NOT_ALLOWED              # code 6 while DRIVING
