"""The command semantics of shared/drive/robot.py over shared/protocol/endpoint.py,
frame in, frame out, on a trivial plant (tests/unit_plant.py)."""
from hypothesis import given, settings, strategies as st

from shared.drive import config
from shared.drive.robot import Robot as RobotSide
from shared.protocol import frame as fr
from shared.protocol import messages as m
from unit_plant import UnitPlant

DEFAULT_GAINS = config.DEFAULT_GAINS.to_wire()
DEFAULT_PARAMS = config.DEFAULT_PARAMS.to_wire()


class Robot:
    """The robot side on a unit plant, with a decoder for its replies and a
    clock; it has said HELLO (session 1) unless hello=False."""

    def __init__(self, slip_tps=0, hello=True):
        self.now_ms = 0
        self.responder = RobotSide()
        self.plant = UnitPlant(right_slip_tps=slip_tps)
        self.decoder = fr.FrameDecoder()
        self.seq = 0
        self.telemetry = []
        self.hello_done = hello
        if hello:
            assert self.send("HELLO", (1,))[0] == "VERSION"

    def send_raw(self, wire):
        frames = self.decoder.feed(self.responder.receive(wire, self.now_ms))
        return [(m.BY_ID[f.msg_id].name, f.seq, m.BY_ID[f.msg_id].unpack(f.payload)) for f in frames]

    def wire(self, name, values=(), seq=None):
        spec = m.BY_NAME[name]
        if seq is None:
            self.seq = (self.seq + 1) & 0xFF
            seq = self.seq
        return fr.encode_frame(m.COMMAND, seq, spec.msg_id, spec.pack(values))

    def send(self, name, values=(), seq=None):
        replies = self.send_raw(self.wire(name, values, seq))
        assert len(replies) == 1
        return replies[0]

    def run(self, ms, step=1, heartbeat_ms=100):
        """ms of robot time; a present host's HEARTBEAT every heartbeat_ms
        (None: the host is silent), else the watchdog stops every motion."""
        for _ in range(ms // step):
            if heartbeat_ms and self.now_ms % heartbeat_ms < step and self.hello_done:
                self.send_raw(self.wire("HEARTBEAT", (1, 0)))
            self.now_ms += step
            r = self.responder
            self.plant.step(r.left_pwm, r.right_pwm, step)
            out = r.tick(self.now_ms, self.plant.left_ticks, self.plant.right_ticks)
            for f in self.decoder.feed(out):
                self.telemetry.append((f.seq, m.BY_ID[f.msg_id].unpack(f.payload)))

    def state(self):
        return self.send("GET_STATUS")[2][0]


def nack(reply):
    name, _, values = reply
    assert name == "NACK", reply
    return values[1]


def test_hello_returns_version_and_capabilities():
    robot = Robot()
    name, seq, values = robot.send("HELLO", (0x1234,), seq=77)
    assert (name, seq) == ("VERSION", 77)
    assert values[0] == m.PROTOCOL_VERSION and values[3] == 62 and values[4] == 0x1234
    assert values[2] & m.CAP_TELEMETRY


def test_every_command_gets_exactly_one_reply_with_its_sequence_number():
    robot = Robot()
    robot.send("HELLO", (1,))
    for spec in m.SPECS:
        if spec.kind != m.COMMAND:
            continue
        values = tuple(f[2] for f in spec.fields)
        if spec.name == "HEARTBEAT":
            values = (1, 1000)
        name, seq, reply = robot.send(spec.name, values, seq=0x40 + spec.msg_id)
        assert seq == 0x40 + spec.msg_id
        assert name in ("ACK", "NACK", spec.reply)
        if name in ("ACK", "NACK"):
            assert reply[0] == spec.msg_id
        robot.send("STOP")


def test_a_retransmit_is_re_acked_and_not_executed_twice():
    robot = Robot()
    move = robot.wire("MOVE", (300, 100), seq=9)
    first = robot.send_raw(move)
    again = robot.send_raw(move)
    assert first == again == [("ACK", 9, (m.BY_NAME["MOVE"].msg_id,))]
    assert robot.responder.executed["MOVE"] == 1
    assert robot.responder.endpoint.duplicates == 1
    # A different command with the same seq is new, not a duplicate.
    assert nack(robot.send("MOVE", (100, 100), seq=9)) == m.ERR_BUSY


def test_a_late_retransmit_after_stop_is_still_recognised():
    robot = Robot()
    move = robot.wire("MOVE", (300, 100), seq=20)
    robot.send_raw(move)
    robot.send("STOP", seq=21)
    assert robot.send_raw(move)[0][0] == "ACK"
    assert robot.responder.executed["MOVE"] == 1
    assert robot.state() == m.STATE_STOPPED


@given(st.sampled_from([s for s in m.SPECS if s.kind == m.COMMAND and s.fields]), st.data())
@settings(max_examples=150, deadline=None)
def test_out_of_range_is_nacked_with_the_field_and_changes_nothing(spec, data):
    robot = Robot()
    robot.send("HEARTBEAT", (1, 700))
    robot.send("SET_TELEMETRY", (0,))
    robot.send("MOVE", (30, 100))
    robot.run(400)  # odometry and encoders away from zero, back to IDLE

    def snapshot():
        # The whole STATUS but the counters a command must move (last_error,
        # frames_ok, nacks_sent), the gains, the params, and the session.
        status = list(robot.send("GET_STATUS")[2])
        for i in (1, 8, 11):
            status[i] = None
        r = robot.responder
        return (status, robot.send("GET_GAINS")[2], robot.send("GET_PARAMS")[2],
                r.session_id, r.watchdog_ms, r.telemetry_rate_hz, dict(r.executed))
    before = snapshot()
    assert before[0][2] > 0 and before[0][4] > 0
    index = data.draw(st.integers(0, len(spec.fields) - 1))
    values = [f[2] for f in spec.fields]
    if spec.name == "HEARTBEAT":
        values[0] = 1
    name, low, high = spec.fields[index][0], spec.fields[index][2], spec.fields[index][3]
    limits = {"B": (0, 255), "b": (-128, 127), "H": (0, 65535), "h": (-32768, 32767),
              "I": (0, 2 ** 32 - 1), "i": (-2 ** 31, 2 ** 31 - 1)}[spec.fields[index][1]]
    choices = []
    if low > limits[0]:
        choices.append(st.integers(limits[0], low - 1))
    if high < limits[1]:
        choices.append(st.integers(high + 1, limits[1]))
    if not choices:
        return  # the field's range is its whole type
    values[index] = data.draw(st.one_of(choices))
    reply = robot.send(spec.name, tuple(values))
    assert reply[0] == "NACK" and reply[2][1] == m.ERR_OUT_OF_RANGE and reply[2][2] == index, name
    after = snapshot()
    executed = dict(after[-1])
    for query in ("GET_STATUS", "GET_GAINS", "GET_PARAMS"):
        executed[query] -= 1  # snapshot()'s own queries
    assert after[:-1] == before[:-1] and executed == before[-1]


def test_motion_runs_to_completion_and_busy_meanwhile():
    robot = Robot()
    assert robot.send("MOVE", (150, 150))[0] == "ACK"
    assert robot.state() == m.STATE_MOVING
    assert nack(robot.send("TURN", (90, 90))) == m.ERR_BUSY
    assert nack(robot.send("SET_PARAMS", DEFAULT_PARAMS)) == m.ERR_NOT_ALLOWED
    assert nack(robot.send("CLEAR")) == m.ERR_NOT_ALLOWED
    robot.run(2500)
    status = robot.send("GET_STATUS")[2]
    assert status[0] == m.STATE_IDLE
    ticks = round(150 * 192 / (3.141592653589793 * 65))
    assert abs(status[2] - ticks) <= 1 and abs(status[3] - ticks) <= 1
    assert abs(status[4] - 150) <= 2  # x_mm


def test_goto_turns_then_drives():
    robot = Robot()
    assert robot.send("GOTO_SETPOINT", (m.SETPOINTS.index("L"), 200))[0] == "ACK"
    assert robot.state() == m.STATE_TURNING
    robot.run(1000)
    assert robot.state() == m.STATE_TURNING
    robot.run(1500)
    assert robot.state() == m.STATE_MOVING
    robot.run(3000)
    status = robot.send("GET_STATUS")[2]
    assert status[0] == m.STATE_IDLE
    assert abs(status[6] - 90000) < 1500  # heading_mdeg
    assert abs(status[5] - 300) < 10       # y_mm: it went left


def test_stop_stops_in_any_state():
    robot = Robot()
    robot.send("DRIVE_OPEN_LOOP", (120, 120, 0))
    assert robot.state() == m.STATE_DRIVING
    assert robot.send("DRIVE_OPEN_LOOP", (100, -100, 0))[0] == "ACK"  # manual updates are fine
    assert nack(robot.send("MOVE", (100, 100))) == m.ERR_BUSY
    assert robot.send("STOP")[0] == "ACK"
    assert robot.state() == m.STATE_STOPPED
    assert robot.send("MOVE", (100, 100))[0] == "ACK"


def test_encoder_discrepancy_disconnects_and_only_clear_reconnects():
    robot = Robot(slip_tps=200)  # the right encoder loses 200 ticks/s while driven
    robot.responder.brain.settings.loop_structure = config.STRUCTURE_SINGLE  # no correction
    robot.send("MOVE", (1000, 200))
    robot.run(1500)
    assert robot.state() == m.STATE_DISCONNECTED
    assert robot.responder.left_pwm == robot.responder.right_pwm == 0
    for name, values in (("MOVE", (100, 100)), ("TURN", (90, 90)), ("GOTO_SETPOINT", (0, 100)),
                         ("DRIVE_OPEN_LOOP", (100, 100, 0))):
        reply = robot.send(name, values)
        assert nack(reply) == m.ERR_DISCONNECTED and reply[2][3] == m.STATE_DISCONNECTED
    assert robot.send("STOP")[0] == "ACK"
    assert robot.state() == m.STATE_DISCONNECTED  # STOP is not CLEAR
    assert robot.send("SET_GAINS", DEFAULT_GAINS)[0] == "ACK"  # tuning is still allowed
    assert robot.send("CLEAR")[0] == "ACK"
    status = robot.send("GET_STATUS")[2]
    assert status[0] == m.STATE_IDLE and status[1] == 0 and status[4:7] == (0, 0, 0)
    assert robot.send("MOVE", (100, 100))[0] == "ACK"


def test_per_wheel_loops_correct_what_one_loop_cannot():
    """The same slipping encoder under per_wheel loops: each wheel follows the
    reference on its own, so the discrepancy never builds up."""
    robot = Robot(slip_tps=200)
    robot.send("MOVE", (1000, 200))
    robot.run(8000)
    status = robot.send("GET_STATUS")[2]
    assert status[0] == m.STATE_IDLE and abs(status[2] - status[3]) <= 2


def test_heartbeat_needs_the_session_of_the_last_hello():
    robot = Robot(hello=False)
    assert nack(robot.send("HEARTBEAT", (5, 1000))) == m.ERR_NO_SESSION  # no HELLO since boot
    robot.send("HELLO", (5,))
    assert robot.send("HEARTBEAT", (5, 1000))[0] == "ACK"
    # another session: the host whose HELLO it was has lost the robot
    assert nack(robot.send("HEARTBEAT", (6, 1000))) == m.ERR_SESSION_TAKEN
    robot.responder.power_on(robot.now_ms)  # the board resets
    assert nack(robot.send("HEARTBEAT", (5, 1000))) == m.ERR_NO_SESSION


def test_no_motion_and_no_settings_before_a_hello_since_boot():
    robot = Robot(hello=False)
    commands = [("MOVE", (100, 100)), ("TURN", (90, 90)), ("GOTO_SETPOINT", (0, 100)),
                ("DRIVE_OPEN_LOOP", (100, 100, 0)),
                ("SET_GAINS", DEFAULT_GAINS), ("SET_PARAMS", DEFAULT_PARAMS),
                ("SET_TELEMETRY", (10,))]
    for name, values in commands:
        reply = robot.send(name, values)
        assert reply[0] == "NACK" and reply[2][1] == m.ERR_NO_SESSION, name
        assert reply[2][0] == m.BY_NAME[name].msg_id
        assert m.ERROR_NAMES[reply[2][1]] == "no session"
    assert not any(robot.responder.executed.get(name) for name, _ in commands)
    robot.run(200)
    assert robot.responder.state == m.STATE_IDLE and robot.responder.left_pwm == 0
    for name in ("PING", "STOP", "GET_STATUS", "GET_GAINS", "GET_PARAMS", "CLEAR"):
        assert robot.send(name)[0] != "NACK", name  # queries and STOP always work
    robot.send("HELLO", (9,))
    for name, values in commands:
        assert robot.send(name, values)[0] == "ACK", name
        robot.send("STOP")
    # a reset forgets the session: motion is refused again until the next HELLO
    robot.responder.power_on(robot.now_ms)
    assert nack(robot.send("MOVE", (100, 100))) == m.ERR_NO_SESSION
    assert robot.responder.state == m.STATE_IDLE


def test_watchdog_stops_the_motors_when_the_host_goes_quiet():
    robot = Robot()
    robot.send("HELLO", (5,))
    robot.send("HEARTBEAT", (5, 300))
    robot.send("MOVE", (2000, 100))
    robot.run(200, heartbeat_ms=None)
    robot.send("HEARTBEAT", (5, 300))  # fed in time: still moving
    robot.run(250, heartbeat_ms=None)
    assert robot.responder.state == m.STATE_MOVING
    robot.run(100, heartbeat_ms=None)
    assert robot.responder.state == m.STATE_STOPPED
    assert robot.send("GET_STATUS")[2][14] == 1  # watchdog_stops


def test_telemetry_at_the_set_rate_with_consecutive_sequence_numbers():
    robot = Robot()
    robot.send("SET_TELEMETRY", (50,))
    robot.send("MOVE", (500, 100))
    robot.run(1000, step=2)
    assert 49 <= len(robot.telemetry) <= 51
    seqs = [s for s, _ in robot.telemetry]
    assert seqs == list(range(len(seqs)))
    assert robot.telemetry[-1][1][1] == m.STATE_MOVING
    assert robot.telemetry[-1][1][8] == DEFAULT_GAINS[0]  # forward Kp in use
    assert robot.telemetry[-1][1][6] > 0  # left_pwm
    robot.send("SET_TELEMETRY", (0,))
    robot.telemetry.clear()
    robot.run(200)
    assert robot.telemetry == []


def test_corrupted_command_gets_an_advisory_nack_and_nothing_runs():
    robot = Robot()
    wire = bytearray(robot.wire("MOVE", (100, 100), seq=33))
    wire[5] ^= 0x10  # a payload byte (wire[6] is a COBS code byte)
    replies = robot.send_raw(bytes(wire))
    assert replies and replies[0][0] == "NACK" and replies[0][2][1] == m.ERR_BAD_CRC
    assert "MOVE" not in robot.responder.executed


def test_unknown_id_and_bad_length_with_good_crc_are_nacked():
    from shared.protocol.cobs import cobs_encode
    from shared.protocol.crc16 import crc16

    def reframe(raw):
        body = cobs_encode(raw)
        return body + bytes(fr.trailer_bytes(crc16(body))) + b"\x00"
    robot = Robot()
    version = m.PROTOCOL_VERSION
    replies = robot.send_raw(reframe(bytes([version, m.COMMAND, 50, 0x30])))
    assert replies[0][1] == 50 and replies[0][2][:2] == (0x30, m.ERR_UNKNOWN_ID)
    move_id = m.BY_NAME["MOVE"].msg_id
    replies = robot.send_raw(reframe(bytes([version, m.COMMAND, 51, move_id, 1, 2])))
    assert replies[0][2][:2] == (move_id, m.ERR_BAD_LENGTH)
    status = robot.send("GET_STATUS")[2]
    assert status[1] == m.ERR_BAD_LENGTH and status[11] == 2  # last_error, nacks_sent


def test_noise_gets_no_reply():
    robot = Robot()
    assert robot.send_raw(bytes(range(1, 200)) + b"\x00\x00\x07\x00") == []


def test_a_frame_too_short_for_a_header_gets_no_answer_but_is_counted():
    robot = Robot()
    ping = robot.wire("PING")
    nacks = robot.responder.endpoint.nacks_sent
    assert robot.send_raw(ping[:5] + b"\x00") == []  # 5 bytes: header and trailer cannot fit
    assert robot.responder.endpoint.decoder.counts[fr.REJECT_SHORT] == 1
    assert robot.responder.endpoint.nacks_sent == nacks
    assert robot.send_raw(ping)[0][0] == "ACK"


def test_set_and_get_gains_and_params_round_trip():
    robot = Robot()
    gains = (9 << 16, 72, 2 << 16, 21 << 16, 4, 90112, 1, 1 << 15, 1 << 14, 3 << 16, 1, 2)
    assert robot.send("SET_GAINS", gains)[0] == "ACK"
    assert robot.send("GET_GAINS")[2] == gains
    # kp and kd are held at 2**-8 (ki at 2**-16): GET_GAINS tells what was applied.
    finer = (9 << 16, 70, (2 << 16) + 100) + gains[3:]
    assert robot.send("SET_GAINS", finer)[0] == "ACK"
    assert robot.send("GET_GAINS")[2] == (9 << 16, 70, 2 << 16) + gains[3:]
    params = (66000, 150000, 390, 60, 25)
    assert robot.send("SET_PARAMS", params)[0] == "ACK"
    assert robot.send("GET_PARAMS")[2] == params


def test_clear_zeroes_the_encoder_counts_odometry_and_counters():
    robot = Robot()
    robot.send_raw(b"\x05\x05\x05\x05\x05\x05\x05\x05\x05\x00")
    robot.send("MOVE", (100, 200))
    robot.run(1500)
    status = robot.send("GET_STATUS")[2]
    assert status[2] > 0 and status[4] > 0 and status[9] + status[10] > 0
    robot.send("CLEAR")
    status = robot.send("GET_STATUS")[2]
    assert status[2:7] == (0, 0, 0, 0, 0) and status[9] == status[10] == 0
    # ...and count on from that zero: a move after CLEAR reads the same
    # counts it would from a fresh boot's zero.
    robot.send("MOVE", (100, 200))
    robot.run(1500)
    status = robot.send("GET_STATUS")[2]
    assert status[0] == m.STATE_IDLE and 0 < status[2] == robot.responder.brain.last_left
    assert abs(status[4] - 100) <= 5 and abs(status[5]) <= 5  # x_mm, y_mm from the new origin


TYPE_RANGES = {"B": (0, 255), "b": (-128, 127), "H": (0, 65535), "h": (-32768, 32767),
               "I": (0, 2 ** 32 - 1), "i": (-2 ** 31, 2 ** 31 - 1)}
any_command = st.sampled_from([s for s in m.SPECS if s.kind == m.COMMAND]).flatmap(
    lambda spec: st.tuples(st.just(spec), st.integers(0, 255), st.tuples(
        *[st.integers(*TYPE_RANGES[f[1]]) for f in spec.fields])))


@given(st.lists(st.one_of(st.binary(max_size=80), any_command), max_size=25),
       st.lists(st.integers(0, 300), max_size=25))
@settings(max_examples=300, deadline=None)
def test_the_robot_side_never_raises_and_only_sends_valid_replies(items, steps_ms):
    responder = RobotSide()
    plant = UnitPlant(right_slip_tps=100)
    decoder = fr.FrameDecoder()
    now = 0
    responder.receive(fr.encode_frame(m.COMMAND, 0, m.ID_HELLO, m.pack("HELLO", (1,))), now)
    for i, item in enumerate(items):
        if isinstance(item, bytes):
            wire = item
        else:
            spec, seq, values = item
            wire = fr.encode_frame(m.COMMAND, seq, spec.msg_id, spec.pack(values))
        out = responder.receive(wire, now)
        for _ in range(steps_ms[i] if i < len(steps_ms) else 0):
            now += 1
            plant.step(responder.left_pwm, responder.right_pwm, 1)
            out += responder.tick(now, plant.left_ticks, plant.right_ticks)
        for frame in decoder.feed(out):
            assert frame.kind in (m.REPLY, m.TELEMETRY)
        assert decoder.rejects == 0
        assert responder.state in m.STATE_NAMES


MICROPYTHON_TICK = r"""
import gc
from shared.drive.robot import Robot
from shared.protocol import frame as fr, messages as m
r = Robot()
enc = fr.FrameEncoder()
wheels = [0, 0]  # milli-ticks: the unit plant, in integers
def cmd(seq, name, vals, now):
    s = m.BY_NAME[name]
    r.receive(bytes(enc.encode(m.COMMAND, seq, s.msg_id, s.pack(vals))), now)
def step(t):
    left = r.left_pwm
    right = r.right_pwm
    wheels[0] += 4 * (left - 30 if left > 30 else (left + 30 if left < -30 else 0))
    wheels[1] += 4 * (right - 30 if right > 30 else (right + 30 if right < -30 else 0))
    r.tick(t, wheels[0] // 1000, wheels[1] // 1000)
def measure(t, steps):
    # warm-up, then `steps` ticks 1 ms apart (a while loop: no range object)
    end = t + 40
    while t < end:
        step(t)
        t += 1
    gc.collect()
    before = gc.mem_alloc()
    end = t + steps
    while t < end:
        step(t)
        t += 1
    return gc.mem_alloc() - before
cmd(1, "HELLO", (5,), 0)
cmd(2, "HEARTBEAT", (5, m.WATCHDOG_MAX_MS), 0)
print("idle", measure(0, 400), m.STATE_NAMES[r.state])
cmd(3, "MOVE", (3000, 150), 500)
print("moving", measure(500, 400), m.STATE_NAMES[r.state])
cmd(4, "SET_TELEMETRY", (100,), 1000)
print("moving+telemetry", measure(1000, 400), m.STATE_NAMES[r.state], r.endpoint.telemetry_seq)
cmd(5, "STOP", (), 1500)
cmd(6, "TURN", (300, 90), 1500)
print("turning+telemetry", measure(1500, 400), m.STATE_NAMES[r.state], r.endpoint.telemetry_seq)
cmd(7, "STOP", (), 2000)
cmd(8, "SET_GAINS", (12 << 16, 16384, 4 << 16, 12 << 16, 16384, 4 << 16, 1, 1966, 9830, 87381, 22, 43690), 2000)
cmd(9, "MOVE", (3000, 150), 2000)
print("fuzzy+telemetry", measure(2000, 400), m.STATE_NAMES[r.state], r.brain.left_controller.controller.fuzzy)
cmd(10, "STOP", (), 2500)
cmd(11, "DRIVE_OPEN_LOOP", (120, -90, 0), 2500)
print("driving+telemetry", measure(2500, 400), m.STATE_NAMES[r.state], r.brain.last_left)
"""


def test_micropython_responder_tick_allocates_nothing_idle_or_moving(micropython):
    from conftest import run_micropython
    result = run_micropython(micropython, MICROPYTHON_TICK)
    assert result.returncode == 0, result.stdout + result.stderr
    lines = dict((line.split()[0], line.split()[1:]) for line in result.stdout.splitlines())
    assert lines["idle"] == ["0", "IDLE"], result.stdout
    assert lines["moving"] == ["0", "MOVING"], result.stdout
    assert lines["moving+telemetry"][:2] == ["0", "MOVING"], result.stdout
    assert int(lines["moving+telemetry"][2]) >= 40  # telemetry frames were built meanwhile
    assert lines["turning+telemetry"][:2] == ["0", "TURNING"], result.stdout
    assert lines["fuzzy+telemetry"] == ["0", "MOVING", "True"], result.stdout
    assert lines["driving+telemetry"][:2] == ["0", "DRIVING"], result.stdout
    assert int(lines["driving+telemetry"][2]) > 0  # the wheels turned





MICROPYTHON_RECEIVE = r"""
import gc
from shared.drive.robot import Robot
r = Robot()
stream = (b"\x11" * 39 + b"\x00") * 25 + b"\x00\x00" + b"\x42" * 100 + b"\x00"
one = memoryview(stream)
views = [one[i:i + 1] for i in range(len(stream))]  # made before measuring
def feed():
    i = 0
    n = len(views)
    gc.collect()
    before = gc.mem_alloc()
    while i < n:
        r.receive(views[i], 0)
        i += 1
    return gc.mem_alloc() - before
feed()
print("bytes", len(stream), "allocated", feed(), "rejects", r.endpoint.decoder.rejects)
whole = bytes(stream)
def chunk():
    # measured in a function: a new global name would grow the globals dict
    gc.collect()
    before = gc.mem_alloc()
    r.receive(whole, 0)
    return gc.mem_alloc() - before
print("chunk", len(whole), "allocated", chunk())
"""


def test_micropython_receive_allocates_nothing_for_bytes_that_complete_no_command(micropython):
    from conftest import run_micropython
    result = run_micropython(micropython, MICROPYTHON_RECEIVE)
    assert result.returncode == 0, result.stdout + result.stderr
    words = result.stdout.split()
    assert words[:4] == ["bytes", "1103", "allocated", "0"], result.stdout
    assert int(words[5]) == 2 * 26  # 25 CRC rejects and one oversize per pass
    assert words[6:] == ["chunk", "1103", "allocated", "0"], result.stdout


def test_a_leading_zero_after_boot_and_after_a_reject_and_only_then():
    responder = RobotSide()
    ping = fr.encode_frame(m.COMMAND, 1, m.BY_NAME["PING"].msg_id)
    hello = fr.encode_frame(m.COMMAND, 2, m.ID_HELLO, m.pack("HELLO", (3,)))
    first = responder.receive(hello, 0)
    assert first[:1] == b"\x00" and first.count(0) == 2  # lead + its own delimiter
    second = responder.receive(ping, 0)
    assert second[:1] != b"\x00" and second.count(0) == 1
    # a rejected chunk (noise, a cut frame): the next frame we send starts with 0x00
    assert responder.receive(ping[:6] + b"\x00", 0) == b""
    third = responder.receive(fr.encode_frame(m.COMMAND, 3, m.BY_NAME["PING"].msg_id), 0)
    assert third[:1] == b"\x00"
    assert responder.receive(b"\x00\x00", 0) == b""  # empty chunks are not rejects
    assert responder.receive(fr.encode_frame(m.COMMAND, 4, m.BY_NAME["PING"].msg_id), 0)[:1] != b"\x00"
    responder.receive(fr.encode_frame(m.COMMAND, 5, m.BY_NAME["SET_TELEMETRY"].msg_id,
                                      m.pack("SET_TELEMETRY", (100,))), 0)
    responder.receive(b"\x55\x00", 0)  # a reject, then telemetry is what we send next
    telemetry = bytes(responder.tick(10))
    assert telemetry[:1] == b"\x00" and len(telemetry) == 1 + fr.frame_length(33)
    assert bytes(responder.tick(20))[:1] != b"\x00"
    # a cut reply followed by the next one still decodes that next one
    decoder = fr.FrameDecoder()
    assert [f.seq for f in decoder.feed(second[:5] + third)] == [3]
    responder.power_on(30)  # a reset: the first frame after boot leads with 0x00 again
    assert responder.receive(hello, 30)[:1] == b"\x00"


def test_gains_beyond_the_uno_and_geometry_it_cannot_hold_are_nacked():
    """Gains: SET_GAINS's ranges are what the Uno's formats hold, so the field
    is named. Geometry: no one field is at fault, so detail 255."""
    robot = Robot()
    gains_before = robot.send("GET_GAINS")[2]
    params_before = robot.send("GET_PARAMS")[2]
    fuzzy_without_ke = list(DEFAULT_GAINS)
    fuzzy_without_ke[6], fuzzy_without_ke[7] = 1, 7   # ke below 1/8192
    reply = robot.send("SET_GAINS", tuple(fuzzy_without_ke))
    assert reply[0] == "NACK" and reply[2][1:3] == (m.ERR_OUT_OF_RANGE, 7)
    too_stiff = list(DEFAULT_GAINS)
    too_stiff[0] = m.Q16_MAX_KP_KD + 1
    reply = robot.send("SET_GAINS", tuple(too_stiff))
    assert reply[0] == "NACK" and reply[2][1:3] == (m.ERR_OUT_OF_RANGE, 0)
    one_tick_per_turn = (10000, 140000, 1, 40, 30)   # 31 mm of travel per tick
    reply = robot.send("SET_PARAMS", one_tick_per_turn)
    assert reply[0] == "NACK" and reply[2][1:3] == (m.ERR_OUT_OF_RANGE, m.NO_DETAIL)
    assert robot.send("GET_GAINS")[2] == gains_before
    assert robot.send("GET_PARAMS")[2] == params_before


# -- SAVE and the settings image (shared/drive/settings_image.py) ------------------
from shared.drive import identity, settings_image  # noqa: E402

CUSTOM_GAINS = (9 << 16, 1 << 14, 3 << 16, 10 << 16, 0, 2 << 16, 1, 2000, 9000, 1 << 16,
                5000, 40000)
CUSTOM_PARAMS = (66000, 150000, 384, 55, 25)


def settings_of(robot):
    return robot.send("GET_STATUS")[2][m.BY_NAME["STATUS"].field_names.index("settings")]


def reset(robot):
    robot.responder.power_on(robot.now_ms)
    assert robot.send("HELLO", (1,))[0] == "VERSION"


def test_save_survives_a_reset_and_status_says_where_the_settings_came_from():
    robot = Robot()
    assert settings_of(robot) == m.SETTINGS_DEFAULTS
    assert robot.send("SET_GAINS", CUSTOM_GAINS)[0] == "ACK"
    assert robot.send("SET_PARAMS", CUSTOM_PARAMS)[0] == "ACK"
    before = robot.send("GET_GAINS")[2], robot.send("GET_PARAMS")[2]
    reset(robot)                       # not saved yet: a reset forgets them
    assert robot.send("GET_GAINS")[2] == DEFAULT_GAINS
    assert robot.send("SET_GAINS", CUSTOM_GAINS)[0] == "ACK"
    assert robot.send("SET_PARAMS", CUSTOM_PARAMS)[0] == "ACK"
    assert robot.send("SAVE") == ("ACK", robot.seq, (m.BY_NAME["SAVE"].msg_id,))
    assert settings_of(robot) == m.SETTINGS_DEFAULTS   # it tells of this boot, not of SAVE
    reset(robot)
    assert (robot.send("GET_GAINS")[2], robot.send("GET_PARAMS")[2]) == before
    assert settings_of(robot) == m.SETTINGS_LOADED
    robot.run(100)
    assert robot.send("MOVE", (100, 150))[0] == "ACK"   # and the robot drives on them
    robot.run(3000)
    assert robot.state() == m.STATE_IDLE
    status = robot.send("GET_STATUS")[2]
    assert abs(status[2] - 100 * 384 / (66 * 3.14159265)) < 8   # 384 ticks per 66 mm turn


def test_save_writes_only_the_image_and_what_it_writes_is_settings_image_encode():
    robot = Robot()
    robot.send("SET_GAINS", CUSTOM_GAINS)
    robot.send("SAVE")
    storage = robot.responder.storage
    image = settings_image.encode(config.Gains.from_wire(CUSTOM_GAINS), config.DEFAULT_PARAMS)
    assert settings_image.read_image(storage) == image
    start = settings_image.IMAGE_ADDRESS
    # and the identity, drawn at the HELLO: nothing else
    assert identity.read(storage) == (robot.responder.robot_id, 0)
    record = slice(identity.IDENTITY_ADDRESS, identity.IDENTITY_ADDRESS + identity.IDENTITY_BYTES)
    rest = bytearray(storage)
    rest[record] = b"\xff" * identity.IDENTITY_BYTES
    assert set(rest[:start] + rest[start + len(image):]) == {0xFF}
    assert len(storage) == 1024


def test_save_is_refused_while_a_motion_runs_and_before_a_hello():
    robot = Robot(hello=False)
    assert nack(robot.send("SAVE")) == m.ERR_NO_SESSION
    robot.send("HELLO", (1,))
    for command in (("MOVE", (300, 100)), ("TURN", (90, 90)), ("DRIVE_OPEN_LOOP", (90, 90, 0))):
        assert robot.send(*command)[0] == "ACK"
        robot.run(50)
        assert robot.state() in m.MOTION_STATES
        assert nack(robot.send("SAVE")) == m.ERR_NOT_ALLOWED, command
        robot.send("STOP")
    assert set(settings_image.read_image(robot.responder.storage)) == {0xFF}  # nothing saved
    assert "SAVE" not in robot.responder.executed
    assert robot.send("SAVE")[0] == "ACK"                   # STOPPED: allowed
    assert set(settings_image.read_image(robot.responder.storage)) != {0xFF}


def corrupt(image, how):
    image = bytearray(image)
    if how == "crc":
        image[settings_image.GAINS_OFFSET + 3] ^= 0x40
    elif how == "magic":
        image[0] = ord("X")
    elif how == "version":
        image[2] ^= 1
    elif how == "zeros":
        image[:] = bytes(len(image))
    return bytes(image)


def test_a_stored_image_that_fails_a_check_boots_on_the_defaults_and_says_so():
    for how in ("crc", "magic", "version", "zeros"):
        robot = Robot()
        robot.send("SET_GAINS", CUSTOM_GAINS)
        robot.send("SET_PARAMS", CUSTOM_PARAMS)
        robot.send("SAVE")
        storage = robot.responder.storage
        settings_image.write_image(storage, corrupt(settings_image.read_image(storage), how))
        reset(robot)
        assert settings_of(robot) == m.SETTINGS_REJECTED, how
        assert robot.send("GET_GAINS")[2] == DEFAULT_GAINS, how
        assert robot.send("GET_PARAMS")[2] == DEFAULT_PARAMS, how
        # The bad image stays until a SAVE replaces it: every boot reports it.
        reset(robot)
        assert settings_of(robot) == m.SETTINGS_REJECTED
        robot.send("SAVE")
        reset(robot)
        assert settings_of(robot) == m.SETTINGS_LOADED


def test_an_image_in_range_that_the_integer_path_cannot_hold_is_rejected():
    # In range field by field, but SET_PARAMS NACKs it with detail 255: 31 mm
    # of travel per tick. (Gains in range always fit the seed's fuzzy system.)
    one_tick_per_turn = (10000, 140000, 1, 40, 30)
    for gains, params in ((CUSTOM_GAINS, one_tick_per_turn),):
        image = settings_image.encode(config.Gains.from_wire(tuple(gains)),
                                      config.DriveParams.from_wire(params))
        storage = settings_image.blank_eeprom()
        settings_image.write_image(storage, image)
        responder = RobotSide(storage=storage)
        assert responder.settings_status == m.SETTINGS_REJECTED
        assert responder.brain.gains.to_wire() == DEFAULT_GAINS
        assert responder.brain.params.to_wire() == DEFAULT_PARAMS


def test_a_robot_on_another_robots_eeprom_boots_on_its_saved_settings():
    first = Robot()
    first.send("SET_PARAMS", CUSTOM_PARAMS)
    first.send("SAVE")
    second = RobotSide(storage=first.responder.storage)
    assert second.settings_status == m.SETTINGS_LOADED
    assert second.brain.params.to_wire() == CUSTOM_PARAMS
    assert second.brain.gains.to_wire() == DEFAULT_GAINS


def test_save_of_boot_values_outside_the_wire_is_nacked_and_writes_nothing():
    from shared.drive.brain import DriveBrain
    params = config.DriveParams(pwm_deadband=255)   # the brain takes it; the wire: 0..254
    responder = RobotSide(DriveBrain(params=params))
    robot = Robot()
    robot.responder = responder
    robot.send("HELLO", (1,))
    reply = robot.send("SAVE")
    assert reply[0] == "NACK" and reply[2][1:3] == (m.ERR_OUT_OF_RANGE, m.NO_DETAIL)
    assert set(settings_image.read_image(responder.storage)) == {0xFF}


@given(st.tuples(*[st.integers(f[2], f[3]) for f in m.BY_NAME["SET_GAINS"].fields]))
@settings(max_examples=120, deadline=None)
def test_any_gains_set_gains_accepts_come_back_identical_after_save_and_a_reset(gains):
    robot = Robot()
    if robot.send("SET_GAINS", gains)[0] != "ACK":
        return                       # the integer path refuses them: nothing to save
    applied = robot.send("GET_GAINS")[2]
    assert robot.send("SAVE")[0] == "ACK"
    reset(robot)
    assert settings_of(robot) == m.SETTINGS_LOADED
    assert robot.send("GET_GAINS")[2] == applied
