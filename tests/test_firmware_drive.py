"""The C++ port of the drive brain and the robot (firmware_arduino/alex/src/
drive_geometry.h, profile.h, motor_output.h, odometry.h,
drive_brain.h, robot.h and the generated drive_config.h) against shared/, under
the host g++ with AddressSanitizer and UBSan:
  * drive_config.h is not stale (tools/gen_firmware_drive.py --check);
  * the parts, differentially on many random inputs: the long division
    against geometry.py's exact ratios, the configuration's factors and
    refusals against DriveBrain.configure, the profile, motor output, odometry and its
    trigonometry against shared/drive/;
firmware_arduino/test/drive_host.cpp answers one request a line."""
import json
import random
import subprocess
from fractions import Fraction
import sys

import pytest

from conftest import REPO_ROOT, VECTORS_DIR, host_driver, require_tool
from shared.drive import config, geometry
from shared.drive.brain import DriveBrain
from shared.drive.motor_output import MotorOutput
from shared.drive.odometry import Odometry, cos_q14, sin_q14, wrap_mdeg
from shared.drive.profile import TrapezoidProfile
from shared.drive.robot import Robot
from shared.errors import ConfigError
from shared.protocol import frame as fr
from shared.protocol import messages as m
from unit_plant import UnitPlant

TEST_DIR = REPO_ROOT / "firmware_arduino" / "test"


def test_generated_config_is_not_stale():
    result = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "gen_firmware_drive.py"),
                             "--check"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


def build_host(tmp_path_factory, name):
    return host_driver(tmp_path_factory, TEST_DIR / (name + ".cpp"))


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    return build_host(tmp_path_factory, "drive_host")


def compare(out, expected, lines):
    assert len(out) == len(expected), (len(out), len(expected), out[-3:])
    bad = [(lines[i] if len(lines) == len(out) else "", out[i], expected[i])
           for i in range(len(out)) if out[i] != expected[i]]
    assert not bad, "%d mismatches, first: %r" % (len(bad), bad[:3])


# -- IEEE doubles, as CPython computes them ------------------------------------------
def test_ratio_factors_match_geometry_py_to_the_bit(parts):
    """The long division against Python's exact integers: ratios that round
    up, down and exactly half, near each mantissa boundary, up to 2**62."""
    rng = random.Random(11)
    lines, expected = [], []
    halves = 0
    for _ in range(20000):
        roll = rng.random()
        den = rng.choice((rng.randint(1, 1000), rng.randint(1, 1 << 40), rng.randint(1, (1 << 62) - 1)))
        if roll < 0.3:    # near 2**15 / 2**k: where the shift search turns
            target = Fraction(1 << 15, 1 << rng.randint(0, 15))
            numerator = int(target * den) + rng.randint(-3, 3)
        elif roll < 0.5:  # mantissa + 1/2 exactly at some shift
            shift, mantissa = rng.randint(0, 15), rng.randint(1, (1 << 15) - 1)
            den = rng.randint(1, 1 << 40) * 2 << shift
            numerator = (2 * mantissa + 1) * den // (2 << shift)
            halves += 1
        else:
            numerator = rng.randint(0, (1 << 62) - 1) >> rng.randint(0, 61)
        numerator = min(max(numerator, 0), (1 << 62) - 1)
        lines.append("RF %d %d" % (numerator, den))
        try:
            expected.append("RF %d %d" % geometry.ratio_factor(numerator, den, "x"))
        except ConfigError:
            expected.append("RF -")
        lines.append("RA %d %d" % (numerator, den))
        expected.append("RA %d" % geometry.acceleration_q10(numerator, den))
    compare(parts(lines), expected, lines)
    assert halves > 3000
    assert sum(1 for e in expected if e == "RF -") > 1000
    assert sum(1 for e in expected if e.startswith("RF ") and e.endswith(" 15")) > 1000


# -- the configuration's factors ------------------------------------------------------
def python_factors(d_um, track_um, tpr, accel, turn_accel):
    settings = config.DriveSettings(accel_mm_s2=accel, turn_accel_deg_s2=turn_accel)
    brain = DriveBrain(settings)
    try:
        brain.configure(config.DriveParams(d_um, track_um, tpr))
    except (ConfigError, ValueError):
        return "G -"
    f = brain.factors
    return "G " + " ".join(str(v) for v in (
        f.ticks_per_mm + f.ticks_per_deg + f.move_speed + f.turn_speed
        + (f.move_accel_q10, f.turn_accel_q10) + f.um_per_tick + f.mdeg_per_diff))


def test_configuration_factors_and_refusals_match_drive_brain(parts):
    rng = random.Random(13)
    # pi D / N exactly 4 um per tick with pi as 355/113 (D = 452 k, N = 355 k),
    # accepted, and one tick per revolution more, refused
    cases = [(65000, 140000, 192, 600, 720), (13560, 140000, 10650, 600, 720),
             (13560, 140000, 10651, 600, 720)]
    # the whole SET_PARAMS range, its corners, and the usual robots
    for _ in range(1500):
        roll = rng.random()
        if roll < 0.4:
            case = (rng.randint(10000, 500000), rng.randint(20000, 1000000), rng.randint(1, 20000))
        elif roll < 0.8:
            case = (rng.randint(30000, 120000), rng.randint(80000, 300000),
                    rng.choice((12, 20, 48, 192, 360, 374, 700, 1440, 2048)))
        else:
            case = (rng.choice((10000, 500000, rng.randint(10000, 500000))),
                    rng.choice((20000, 1000000, rng.randint(20000, 1000000))),
                    rng.choice((1, 2, 20000, rng.randint(1, 20000))))
        cases.append(case + (rng.choice((600, 1, 0, rng.randint(1, 5000))),
                             rng.choice((720, 1, rng.randint(1, 5000)))))
    lines = ["G %d %d %d %d %d" % c for c in cases]
    expected = [python_factors(*c) for c in cases]
    compare(parts(lines), expected, lines)
    refused = sum(1 for e in expected if e == "G -")
    assert 50 < refused < len(cases) - 500, refused   # both outcomes, often


# -- the profile, the motor output, the odometry ---------------------------------------
def test_profile_matches_profile_py(parts):
    rng = random.Random(14)
    lines, expected = [], []
    for _ in range(600):
        distance = rng.choice((0, 1, 2, rng.randint(0, 3000), rng.randint(0, 1 << 20), -5))
        cruise = rng.choice((1, rng.randint(1, 4000), rng.randint(1, 40000), 0, -3))
        accel = rng.choice((1, rng.randint(1, 300), rng.randint(1, 40000), 0))
        steps = rng.randint(1, 400)
        lines.append("PS %d %d %d %d" % (distance, cruise, accel, steps))
        profile = TrapezoidProfile()
        profile.start(distance, cruise, accel)
        expected.append("PS %d %d" % (profile.brake_window_q10, profile.target_q10))
        for _ in range(steps):
            position = profile.step()
            expected.append("p %d %d %d" % (position, profile.speed_q10, int(profile.done)))
    compare(parts(lines), expected, lines)  # one request, 1 + steps answer lines
    assert sum(1 for e in expected if e.endswith(" 1")) > 300  # arrivals reached


def test_motor_output_matches_motor_output_py(parts):
    rng = random.Random(15)
    lines, expected = [], []
    output = None
    for _ in range(20000):
        roll = rng.random()
        if roll < 0.02 or output is None:
            args = (rng.randint(0, 254), rng.randint(0, 254), rng.choice((0, -1, 1, 60, 255, 300)))
            output = MotorOutput(*args)
            lines.append("MC %d %d %d" % args)
            expected.append("MC")
        elif roll < 0.75:
            command = rng.choice((0, rng.randint(-300, 300), rng.randint(-5000, 5000)))
            moved = rng.random() < 0.5
            lines.append("MS %d %d" % (command, moved))
            expected.append("M %d" % output.shape(command, moved))
        elif roll < 0.97:
            pwm = rng.choice((0, rng.randint(-255, 255)))
            lines.append("MP %d" % pwm)
            expected.append("M %d" % output.pass_through(pwm))
        else:
            output.stop()
            lines.append("MX")
            expected.append("M %d" % output.pwm)
    compare(parts(lines), expected, lines)


def test_odometry_matches_odometry_py(parts):
    rng = random.Random(16)
    lines, expected = [], []
    odometry = None
    left = right = 0
    for _ in range(30000):
        roll = rng.random()
        if roll < 0.002 or odometry is None:
            while True:
                d, t, tpr = rng.randint(10000, 500000), rng.randint(20000, 1000000), \
                    rng.randint(1, 20000)
                odometry = Odometry()
                try:
                    odometry.configure(*geometry.odometry_factors(d, t, tpr))
                    break
                except ConfigError:
                    continue
            lines.append("OC %d %d %d %d" % (odometry.um_per_tick_m, odometry.um_per_tick_shift,
                                             odometry.mdeg_per_diff_m, odometry.mdeg_per_diff_shift))
            expected.append("OC")
            left = right = 0
        elif roll < 0.005:
            left, right = rng.randint(-10 ** 6, 10 ** 6), rng.randint(-10 ** 6, 10 ** 6)
            odometry.reset(left, right)
            lines.append("OR %d %d" % (left, right))
            expected.append("OR")
        else:
            step = rng.choice((3, 30, 300, 1 << 15))
            left += rng.randint(-step, step)
            right += rng.randint(-step, step) if rng.random() < 0.7 else 0
            odometry.update(left, right)
            lines.append("OU %d %d" % (left, right))
            expected.append("O %d %d %d %d %d" % (odometry.x_um, odometry.y_um,
                                                 odometry.heading_mdeg, odometry.wrapped_mdeg,
                                                 odometry.heading_residual))
    compare(parts(lines), expected, lines)
    assert any(abs(int(e.split()[3])) > 360000 for e in expected if e.startswith("O "))


def test_trigonometry_and_wrapping_match_odometry_py(parts):
    rng = random.Random(17)
    angles = list(range(-180000, 180001, 997)) + [-180000, -90000, 0, 90000, 180000, 89999,
                                                   90001, -90001, -89999]
    angles += [rng.randint(-180000, 180000) for _ in range(5000)]
    lines = ["SC %d" % a for a in angles]
    expected = ["SC %d %d" % (sin_q14(a), cos_q14(a)) for a in angles]
    turns = [rng.randint(-2000000, 2000000) for _ in range(3000)] + [180000, -180000, 540000]
    lines += ["W %d" % a for a in turns]
    expected += ["W %d" % wrap_mdeg(a) for a in turns]
    compare(parts(lines), expected, lines)


# -- the brain: the golden tick traces -------------------------------------------------
SETTING_FIELDS = ("loop_structure", "accel_mm_s2", "turn_accel_deg_s2", "boost_pwm",
                  "slew_pwm_per_tick", "settle_ticks", "settle_ms", "settle_timeout_ms",
                  "setpoint_turn_speed_deg_s", "speed_feedforward_pwm")


def settings_words(overrides):
    defaults = config.DriveSettings()
    unknown = set(overrides) - set(SETTING_FIELDS)
    assert not unknown, unknown  # a scenario setting the C++ brain does not carry
    return [overrides.get(name, getattr(defaults, name)) for name in SETTING_FIELDS]


def scenario_lines(scenario):
    """A scenario of drive_ticks.json as drive_host requests, and the answers
    the vectors hold (shared/'s brain recorded them)."""
    words = settings_words(scenario["settings"]) + scenario["params"] + scenario["gains"]
    lines, expected = ["B " + " ".join(str(w) for w in words)], ["B"]
    events = scenario["events"]
    next_event = 0
    for index, row in enumerate(scenario["ticks"]):
        while next_event < len(events) and events[next_event][0] == index:
            lines.append("E " + " ".join(str(w) for w in events[next_event][1:]))
            expected.append("E")
            next_event += 1
        lines.append("T %d %d %d" % tuple(row[:3]))
        expected.append("T " + " ".join(str(v) for v in row[3:]))
    assert next_event == len(events)
    return lines, expected


def drive_scenarios():
    return json.loads((VECTORS_DIR / "drive_ticks.json").read_text())["scenarios"]


def firmware_scenarios():
    """The scenarios the firmware carries: all but those on another fuzzy
    system (the twin's mirrored-dKp study); the firmware holds the seed's
    Tab 3.1-3.3 only, as DriveSettings.fuzzy_system None means."""
    return [s for s in drive_scenarios() if not s.get("mirror_dkp")]


def test_every_golden_tick_trace_the_firmware_carries_replays_bit_identically(parts):
    assert len(drive_scenarios()) - len(firmware_scenarios()) <= 1  # only the mirrored study
    replayed = 0
    for scenario in firmware_scenarios():
        lines, expected = scenario_lines(scenario)
        out = parts(lines)
        assert len(out) == len(expected), scenario["name"]
        for index, (got, want) in enumerate(zip(out, expected)):
            assert got == want, (scenario["name"], index, lines[index], got, want)
        replayed += len(scenario["ticks"])
    assert replayed > 2000  # every tick of 7 scenarios


# -- the robot: bytes in, bytes out ---------------------------------------------------
@pytest.fixture(scope="module")
def robot_host(tmp_path_factory):
    return build_host(tmp_path_factory, "robot_host")


def hx(data):
    return bytes(data).hex() or "-"


class PythonRobot:
    """robot_host's requests through shared/drive/robot.py."""

    def __init__(self):
        self.robot = Robot()

    def answer(self, line):
        op = line.split()
        if op[0] == "P":
            settings = config.DriveSettings(loop_structure=int(op[3]))
            self.robot = Robot(DriveBrain(settings), build_id=int(op[2]), boot_ms=int(op[1]))
            return "P"
        robot = self.robot
        if op[0] == "W":
            robot.power_on(int(op[1]))
            return "W"
        if op[0] == "X":
            return "O " + hx(robot.receive(b"" if op[2] == "-" else bytes.fromhex(op[2]),
                                           int(op[1])))
        if op[0] == "K":
            telemetry = robot.tick(int(op[1]), int(op[2]), int(op[3]), int(op[4]))
            return "K %d %d %d %d %s" % (int(robot.ticked), robot.state, robot.left_pwm,
                                         robot.right_pwm, hx(telemetry))
        if op[0] == "E":
            robot.storage[int(op[1]) % len(robot.storage)] = int(op[2])
            return "E"
        assert op[0] == "Q"
        brain = robot.brain
        return "Q %d %d %d %d %d %d %d %d %d %d %d" % (
            robot.state, robot.session_id, robot.watchdog_ms, robot.watchdog_stops,
            robot.telemetry_skipped, robot.telemetry_rate_hz, robot.endpoint.last_rx_ms,
            brain.x_mm(), brain.y_mm(), brain.heading_mdeg(), robot.settings_status)


def both_robots(robot_host, lines):
    python = PythonRobot()
    expected = [python.answer(line) for line in lines]
    out = robot_host(lines)
    assert len(out) == len(expected)
    for index, (got, want) in enumerate(zip(out, expected)):
        assert got == want, (index, lines[index], got, want)
    return out


def test_protocol_semantics_vectors_replay_byte_for_byte(robot_host):
    scripts = json.loads((VECTORS_DIR / "protocol_semantics.json").read_text())["scripts"]
    lines, expected = [], []
    for script in scripts:
        lines.append("P %d %d %d" % (script["now_ms"], script["build_id"],
                                     config.DriveSettings().loop_structure))
        expected.append("P")
        for step in script["exchange"]:
            lines.append("X %d %s" % (script["now_ms"], step["send_hex"]))
            expected.append("O " + step["reply_hex"])
    out = robot_host(lines)
    compare(out, expected, lines)
    assert len(scripts) >= 6 and sum(1 for e in expected if e.startswith("O ")) >= 20


def command_frame(name, seq, values):
    spec = m.BY_NAME[name]
    return fr.encode_frame(m.COMMAND, seq, spec.msg_id, spec.pack(values))


def random_fields(rng, name, session):
    spec = m.BY_NAME[name]
    values = []
    for field_name, code, low, high in spec.fields:
        roll = rng.random()
        if field_name == "session_id" and roll < 0.85:
            values.append(session)
        elif roll < 0.04:  # out of range, where the type allows it
            values.append(max(low - 1, TYPE_LIMITS[code][0]) if rng.random() < 0.5
                          else min(high + 1, TYPE_LIMITS[code][1]))
        elif roll < 0.3:
            values.append(rng.choice((low, high)))
        else:
            values.append(rng.randint(low, min(high, low + (high - low) // rng.choice((1, 4, 50)))))
    return values


TYPE_LIMITS = {"B": (0, 0xFF), "b": (-0x80, 0x7F), "H": (0, 0xFFFF), "h": (-0x8000, 0x7FFF),
               "I": (0, 0xFFFFFFFF), "i": (-0x80000000, 0x7FFFFFFF)}
WEIGHTED_COMMANDS = (["MOVE"] * 6 + ["TURN"] * 4 + ["GOTO_SETPOINT"] * 4 + ["DRIVE_OPEN_LOOP"] * 3
                     + ["STOP"] * 2 + ["CLEAR"] * 3 + ["GET_STATUS"] * 3 + ["SET_TELEMETRY"] * 2
                     + ["SET_GAINS"] * 2 + ["SET_PARAMS", "GET_GAINS", "GET_PARAMS", "PING",
                                            "HELLO", "HEARTBEAT", "SAVE", "GET_IDENTITY"])


def random_command(rng, session):
    name = rng.choice(WEIGHTED_COMMANDS)
    if name == "SET_GAINS" and rng.random() < 0.6:  # ALEX's gains, fuzzy on or off, retuned
        values = list(config.DEFAULT_GAINS.to_wire())
        values[6] = rng.randint(0, 1)
        values[0] = values[0] * rng.choice((1, 2, 3)) // 2
    elif name == "SET_PARAMS" and rng.random() < 0.5:
        values = list(config.DEFAULT_PARAMS.to_wire())
        values[3] = rng.choice((5, 40, 400))
    elif name == "DRIVE_OPEN_LOOP":
        values = [rng.randint(-255, 255), rng.randint(-255, 255), rng.choice((0, 300, 1500))]
    elif name in ("MOVE", "TURN") and rng.random() < 0.8:
        values = [rng.randint(-600, 600) if name == "MOVE" else rng.randint(-180, 180),
                  rng.randint(50, 400)]
    elif name == "SET_TELEMETRY" and rng.random() < 0.8:
        values = [rng.choice((0, 7, 50, 100, 333, 500))]
    else:
        values = random_fields(rng, name, session)
    return name, values


def robot_script(rng, millis):
    """A random session on UnitPlant wheels: commands of every kind (in and out
    of range, retransmitted, damaged), resets, a wheel that slips, telemetry
    with a full TX buffer now and then, time in uneven steps. Returns the
    requests and shared/'s answers (its PWMs move the wheels)."""
    python = PythonRobot()
    boot = rng.randrange(1000)
    structure = rng.choice((0, 1))
    lines = ["P %d %d %d" % (boot, rng.randrange(1 << 32), structure)]
    expected = [python.answer(lines[0])]
    plant = UnitPlant(right_slip_tps=rng.choice((0, 0, 40, 300)))
    now, seq, session = boot, 0, rng.randint(1, 3)
    last_frame = b""
    # the encoders' raw counts at boot: anything (the robot's zero is its first tick)
    base = (rng.randint(-10 ** 6, 10 ** 6), rng.randint(-10 ** 6, 10 ** 6))

    def say(line):
        lines.append(line)
        expected.append(python.answer(line))

    say("X %d %s" % (now, hx(command_frame("HELLO", seq, (session,)))))
    while now < boot + millis:
        step = rng.choice((1, 1, 1, 2, 3, 7, 25)) if rng.random() < 0.2 else 1
        plant.step(python.robot.left_pwm, python.robot.right_pwm, step)
        now += step
        roll = rng.random()
        if roll < 0.025:
            seq = (seq + 1) & 0xFF
            if rng.random() < 0.05:
                session = rng.randint(1, 3)
            name, values = random_command(rng, session)
            frame = command_frame(name, seq, values)
            if rng.random() < 0.05:
                frame = bytes(b ^ (1 << rng.randrange(8)) if i == rng.randrange(len(frame)) else b
                              for i, b in enumerate(frame))
            last_frame = frame
            cut = rng.randrange(len(frame) + 1) if rng.random() < 0.2 else len(frame)
            say("X %d %s" % (now, hx(frame[:cut])))
            if cut < len(frame):
                say("X %d %s" % (now, hx(frame[cut:])))
        elif roll < 0.028 and last_frame:
            say("X %d %s" % (now, hx(last_frame)))  # a retransmit
        elif roll < 0.029:
            say("X %d %s" % (now, hx(bytes(rng.randrange(256) for _ in range(rng.randrange(40))))))
        elif roll < 0.02915:
            # A damaged EEPROM image (a byte of it, or of the header), then a reset.
            say("E %d %d" % (rng.randrange(0x40, 0x80), rng.randrange(256)))
            say("W %d" % now)
            say("X %d %s" % (now, hx(command_frame("HELLO", seq, (session,)))))
        elif roll < 0.0292:
            # The board resets (its counts restart from wherever the wheels
            # are: the robot takes its zero at the next tick); the host says HELLO.
            say("W %d" % now)
            say("X %d %s" % (now, hx(command_frame("HELLO", seq, (session,)))))
        elif roll < 0.0296:
            quiet = rng.choice((300, 1600))  # the host goes quiet: the watchdog may stop a motion
            for _ in range(quiet):
                plant.step(python.robot.left_pwm, python.robot.right_pwm, 1)
                now += 1
                say("K %d %d %d 64" % (now, plant.left_ticks + base[0], plant.right_ticks + base[1]))
        room = 64 if rng.random() < 0.9 else rng.randrange(64)
        say("K %d %d %d %d" % (now, plant.left_ticks + base[0], plant.right_ticks + base[1], room))
        if rng.random() < 0.002:
            say("Q")
    say("Q")
    return lines, expected


def test_robot_matches_robot_py_on_random_sessions(robot_host):
    rng = random.Random(21)
    lines, expected = [], []
    for _ in range(12):
        more_lines, more_expected = robot_script(rng, 25000)
        lines += more_lines
        expected += more_expected
    out = robot_host(lines)
    compare(out, expected, lines)
    # the sessions reached every state, telemetry and its skips, and NACKs of each kind
    states = {int(e.split()[2]) for e in expected if e.startswith("K ")}
    assert states == set(range(6)), states
    wire = b"".join(bytes.fromhex(e.split()[-1]) for e in expected
                    if e.startswith(("K ", "O ")) and not e.endswith(" -"))
    decoder = fr.FrameDecoder()
    frames = decoder.feed(wire)
    assert decoder.rejects == 0
    ids = {f.msg_id for f in frames}
    assert ids == {s.msg_id for s in m.SPECS if s.kind != m.COMMAND}
    errors = {f.payload[1] for f in frames if f.msg_id == m.BY_NAME["NACK"].msg_id}
    assert errors >= {m.ERR_BAD_CRC, m.ERR_OUT_OF_RANGE, m.ERR_BUSY, m.ERR_NOT_ALLOWED,
                      m.ERR_DISCONNECTED, m.ERR_SESSION_TAKEN}, errors
    # (every reset here is followed by a HELLO: no session is the semantics
    # vectors' case, test_protocol_semantics_vectors_replay_byte_for_byte)
    skipped = [int(e.split()[5]) for e in expected if e.startswith("Q ")]
    watchdog_stops = [int(e.split()[4]) for e in expected if e.startswith("Q ")]
    assert max(skipped) > 0 and max(watchdog_stops) > 0
    # boots from the defaults, from a SAVEd image and from a rejected one (STATUS.settings)
    boots = {int(e.split()[11]) for e in expected if e.startswith("Q ")}
    assert boots == {m.SETTINGS_DEFAULTS, m.SETTINGS_LOADED, m.SETTINGS_REJECTED}, boots


FUZZ_SEED = 20261218
FUZZ_CHUNKS = 10 ** 6


def test_fuzz_the_robot_without_a_sanitizer_finding(robot_host):
    out = robot_host(["Z %d %d" % (FUZZ_SEED, FUZZ_CHUNKS)], timeout=600)
    assert out[0].startswith("Z OK chunks %d " % FUZZ_CHUNKS), out
    words = out[0].split()
    figures = dict(zip(words[2::2], words[3::2]))
    print("robot fuzz:", figures)
    assert int(figures["acks"]) > 10000 and int(figures["nacks"]) > 10000
    assert int(figures["telemetry"]) > 1000 and int(figures["motion_ticks"]) > 10000
    assert figures["states"] == "0x3f", figures  # every state was reached


def test_the_robot_builds_for_the_avr_without_warnings(tmp_path):
    """avr-g++ -Os with -Wall -Wextra -Werror for the ATmega328P; prints
    avr-size (flash = text + data, static RAM = data + bss) for the record."""
    gxx = require_tool("avr-g++", "apt-get install gcc-avr avr-libc")
    size = require_tool("avr-size", "apt-get install binutils-avr")
    elf = tmp_path / "robot.elf"
    build = subprocess.run([gxx, "-mmcu=atmega328p", "-Os", "-std=c++11", "-Wall", "-Wextra",
                            "-Werror", "-ffunction-sections", "-fdata-sections",
                            "-Wl,--gc-sections", "-o", str(elf), str(TEST_DIR / "robot_avr.cpp")],
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr[-3000:]
    report = subprocess.run([size, str(elf)], capture_output=True, text=True, timeout=60)
    text, data, bss = (int(v) for v in report.stdout.splitlines()[1].split()[:3])
    print("robot core on the ATmega328P: flash %d B, static RAM %d B" % (text + data, data + bss))
    assert text + data <= 32 * 1024 and data + bss <= 2048  # it fits the chip at all


def test_avr_replay_of_the_tick_traces_is_bit_identical(tmp_path):
    """The brain on a simulated ATmega328P (avr-g++ -Os + simavr, whose cycle
    counts are deterministic): every scenario the firmware carries gives
    shared/'s outputs at every tick, and no control tick (a motion's start,
    which configures both controllers, included) takes a millisecond; and the
    whole robot answers a session of commands with shared/'s bytes."""
    for name in ("avr-g++", "avr-size", "simavr"):
        require_tool(name, "apt-get install gcc-avr avr-libc simavr")
    report_path = tmp_path / "avr_drive.json"
    run = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "bench" / "avr_drive.py"),
                          "--json", str(report_path)], capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    report = json.loads(report_path.read_text())
    assert report["replay_bit_identical"] is True
    carried = firmware_scenarios()
    assert sorted(report["scenarios"]) == sorted(s["name"] for s in carried)
    assert report["control_tick"]["n"] == sum(len(s["ticks"]) for s in carried)
    assert report["control_tick"]["max"] < 16000, report["control_tick"]
    # the whole robot, a session of commands on the AVR: shared/'s bytes, every one
    # (the AVR's 16-bit int is where a host-only test can be blind)
    assert report["robot_bit_identical"] is True
    assert report["robot_receive"]["n"] >= 20 and report["robot_tick"]["n"] == 900
    print("AVR control tick:", report["control_tick"], "configure:", report["configure"],
          "robot tick:", report["robot_tick"], "stack:", report["robot_stack_bytes"])
