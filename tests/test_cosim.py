"""The co-simulation: the firmware ELF (firmware_arduino/build/alex.elf, built
here with make when missing or stale) in simavr as the twin's brain, in
lockstep with the plant (host/sim/avr/firmware_brain.py). Commands, motions,
faults, bad input and a reset against the real binary; where the Python brain
is the reference, both run the same bytes at the same simulated times and
must answer alike. The differential test of the traces is
tests/test_cosim_diff.py.

Needs simavr (libsimavr-dev), avr-gcc and arduino-mk: without them the tests
skip with the reason, and with CI=true they fail."""
import math
import os
import random
import subprocess

import pytest

from conftest import REPO_ROOT, missing, require_simavr, require_tool, run_alex
from host.link import Session
from host.link.errors import NackError
from host.sim.build import make_twin
from host.sim.sim_port import SimClock, SimTimePort
from shared.drive.config import CONTROL_PERIOD_MS
from shared.protocol import frame as framing
from shared.protocol import messages as m

SKETCH_DIR = REPO_ROOT / "firmware_arduino"
ARDUINO_MK = "/usr/share/arduino/Arduino.mk"
SESSION_ID = 1


def build_sketch():
    """The sketch's ELF, made (incrementally) with make; skips without the tools."""
    if not (SKETCH_DIR / "Makefile").exists() or not (SKETCH_DIR / "alex" / "alex.ino").exists():
        pytest.skip("the sketch (firmware_arduino/Makefile, alex/alex.ino) is not in this tree")
    require_simavr()
    make = require_tool("make", "apt-get install make")
    require_tool("avr-gcc", "apt-get install gcc-avr avr-libc")
    require_tool("avr-g++", "apt-get install gcc-avr avr-libc")
    if not os.path.exists(ARDUINO_MK):
        missing("arduino-mk not installed (apt-get install arduino-core-avr arduino-mk)")
    built = subprocess.run([make, "-C", str(SKETCH_DIR)], capture_output=True, text=True,
                           timeout=600)
    assert built.returncode == 0, (built.stdout + built.stderr)[-3000:]
    return SKETCH_DIR / "build" / "alex.elf"


@pytest.fixture(scope="module")
def elf():
    return build_sketch()


class Rig:
    """A twin and a Session over its simulated-time port (the commands on the
    control period's grid, as `alex twin --script` sends them)."""

    def __init__(self, firmware=None, course="flat", seed=0, hold=None, auto_reconnect=False,
                 before_open=None):
        self.twin = make_twin(course, seed, hold=hold, firmware=firmware)
        self.port = SimTimePort(self.twin, grid_ms=CONTROL_PERIOD_MS)
        self.session = Session(port=self.port, heartbeat_s=0, boot_wait_s=0, timeout_s=1.0,
                               retries=1, auto_reconnect=auto_reconnect, session_id=SESSION_ID)
        self.clock = SimClock(self.port, self.session)
        if before_open:
            before_open(self)
        self.session.open()

    def request(self, name, values=()):
        """(reply name, fields) or ('NACK', (error, detail, state))."""
        try:
            reply = self.session.request(name, values, validate=False)
        except NackError as nack:
            return "NACK", (nack.error, nack.detail, nack.state)
        return reply.name, tuple(reply.fields.items())

    def wait_idle(self, timeout_ms=30000):
        end = self.twin.now_ms + timeout_ms
        while self.twin.now_ms < end:
            status = self.session.status()
            if status["state"] not in m.MOTION_STATES:
                return status
            self.clock.sleep(0.05)
        raise AssertionError("still moving after %d ms" % timeout_ms)

    def close(self):
        self.session.close()
        brain = self.twin.brain
        if hasattr(brain, "close"):
            brain.close()


@pytest.fixture
def rigs(elf):
    made = []

    def make(*args, **kwargs):
        rig = Rig(*args, **kwargs)
        made.append(rig)
        return rig
    make.made = made
    yield make
    for rig in made:
        rig.close()


def every_command_sequence():
    """One request per command (and queries around the ones that change
    something), in an order every brain accepts."""
    gains_fields = m.BY_NAME["SET_GAINS"].field_names
    return [
        ("PING", ()),
        ("GET_STATUS", ()),
        ("GET_GAINS", ()),
        ("SET_GAINS", "gains"),          # filled from GET_GAINS below, kp_f changed
        ("GET_GAINS", ()),
        ("GET_PARAMS", ()),
        ("SET_PARAMS", "params"),        # filled from GET_PARAMS, disconnect limit changed
        ("GET_PARAMS", ()),
        ("SAVE", ()),
        ("SET_TELEMETRY", (0,)),
        ("HEARTBEAT", (SESSION_ID, 0)),
        ("MOVE", (100, 200)),
        ("GET_STATUS", ()),
        ("STOP", ()),
        ("CLEAR", ()),
        ("TURN", (-30, 90)),
        ("STOP", ()),
        ("GOTO_SETPOINT", (m.SETPOINTS.index("RF"), 150)),
        ("STOP", ()),
        ("DRIVE_OPEN_LOOP", (80, -80, 50)),
        ("GET_STATUS", ()),
        ("STOP", ()),
        ("CLEAR", ()),
        ("HELLO", (SESSION_ID,)),
        ("GET_STATUS", ()),
        ("GET_IDENTITY", ()),
    ], gains_fields


def run_sequence(rig):
    sequence, gains_fields = every_command_sequence()
    out = [("VERSION", tuple(rig.session.version.items()))]
    last = {}
    for name, values in sequence:
        if values == "gains":
            g = dict(last["GAINS"])
            g["kp_f_q16"] += 1 << 16
            values = tuple(g[f] for f in gains_fields)
        elif values == "params":
            p = dict(last["PARAMS"])
            p["disconnect_limit_ticks"] += 5
            values = tuple(p[f] for f in m.BY_NAME["SET_PARAMS"].field_names)
        reply, fields = rig.request(name, values)
        last[reply] = fields
        if reply == "VERSION":
            fields = tuple(kv for kv in fields if kv[0] != "build_id")
        elif reply == "IDENTITY":
            # the robot ids come from each robot's own seed (the Uno's timers,
            # the twin's random number per robot); that each has one is checked
            assert dict(fields)["robot_id"] != 0
            fields = tuple(kv for kv in fields if kv[0] not in ("robot_id", "build_id"))
        out.append((name, reply, fields))
        rig.clock.sleep(0.03)
    return out


def test_every_command_round_trips_to_the_firmware_as_to_the_python_brain(rigs, elf):
    """HELLO, PING, GET_STATUS and every other command, on the real ELF: the
    replies are those of the Python brain given the same bytes at the same
    simulated times, field for field (the build id aside), none is a NACK,
    and nothing reset the firmware (SET_PARAMS's configuration and SAVE's
    EEPROM writes stay within its watchdog)."""
    commands = {s.name for s in m.SPECS if s.kind == m.COMMAND}
    sequence, _ = every_command_sequence()
    assert {name for name, _ in sequence} == commands
    python = run_sequence(rigs())
    firmware = run_sequence(rigs(elf))
    # SET_PARAMS re-runs the brain's configuration, 2.1-2.3 ms on the AVR, time
    # the Python brain's model does not spend; it waits while a control tick
    # is near, as every command does (robot.py commands_open), so it crosses
    # no grid point: every uptime after it is the Python brain's.
    python[0] = tuple(kv for kv in python[0][1] if kv[0] != "build_id")
    firmware[0] = tuple(kv for kv in firmware[0][1] if kv[0] != "build_id")
    assert firmware == python
    assert all(reply != "NACK" for _, reply, _ in firmware[1:])
    assert rigs.made[-1].twin.brain.resets == 0


def plant_pose_error(plant, angle_deg, distance_mm):
    position = math.hypot(plant.x_mm - distance_mm * math.cos(math.radians(angle_deg)),
                          plant.y_mm - distance_mm * math.sin(math.radians(angle_deg)))
    heading = (math.degrees(plant.heading_rad) - angle_deg + 180) % 360 - 180
    return position, heading


def test_move_500_and_turn_90_on_flat_reach_the_target(rigs, elf):
    """The twin's tolerance (tests/test_twin.py, the setpoints): within 5 mm
    and 2 degrees in the plant's truth; the firmware's own count is exact."""
    rig = rigs(elf)
    rig.session.move(500, 200)
    status = rig.wait_idle()
    assert status["state_name"] == "IDLE"
    position, heading = plant_pose_error(rig.twin.plant, 0, 500)
    assert position <= 5 and abs(heading) <= 2
    rig = rigs(elf, seed=1)
    rig.session.turn(90, 90)
    status = rig.wait_idle()
    assert status["state_name"] == "IDLE"
    position, heading = plant_pose_error(rig.twin.plant, 90, 0)
    assert position <= 5 and abs(heading) <= 2
    assert abs(status["heading_mdeg"] - 90000) <= 2000
    assert rig.twin.brain.late_ticks == 0


def test_an_uphill_course_completes_with_fuzzy_pid_on(rigs, elf):
    rig = rigs(elf, course="up", seed=2)
    assert rig.session.set_gains(fuzzy=True)["fuzzy"]
    distance = int(rig.twin.course.length_mm)
    rig.session.move(distance, 200)
    status = rig.wait_idle(60000)
    assert status["state_name"] == "IDLE"
    # the brain's own odometry is on target; the plant's ground path is a few
    # mm short, as the encoders slip uphill (slip_fraction_per_rad)
    assert abs(status["x_mm"] - distance) <= 2 and abs(status["y_mm"]) <= 2
    assert 0 < distance - rig.twin.plant.path_mm <= 30
    assert rig.twin.brain.late_ticks == 0


def test_holding_one_wheel_disconnects(rigs, elf):
    rig = rigs(elf, hold="left")
    rig.session.move(500, 200)
    status = rig.wait_idle()
    assert status["state_name"] == "DISCONNECTED"
    brain = rig.twin.brain
    assert brain.left_pwm == brain.right_pwm == 0
    assert rig.twin.plant.left_ticks == 0 and abs(rig.twin.plant.right_ticks) > 40


def watchdog_stop_ms(rig, timeout_ms):
    """Arms the heartbeat, drives open loop, goes silent: the simulated ms from
    the DRIVE command's sending (on the grid: 1 ms past a control tick; its
    8 + 6 bytes take 1.2 ms more to arrive) to both motors at 0."""
    rig.request("HEARTBEAT", (SESSION_ID, timeout_ms))
    twin = rig.twin
    sent_ms = twin.now_ms + (1 - twin.now_ms) % CONTROL_PERIOD_MS
    rig.session.drive(120, 120, 0)
    assert twin.brain.left_pwm != 0 or twin.run_until(lambda t: t.brain.left_pwm != 0, 50, 1)
    stopped = twin.run_until(lambda t: t.brain.left_pwm == t.brain.right_pwm == 0,
                             timeout_ms + 500, chunk_ms=1)
    assert stopped
    return twin.now_ms - sent_ms


def test_the_link_watchdog_stops_the_motors_within_its_limit_in_simulated_time(rigs, elf):
    """HEARTBEAT 300 ms, then silence: the motors stop within the timeout and
    one control period (robot.py checks it on control ticks), on the same
    millisecond as the Python brain's."""
    timeout_ms = 300
    firmware = rigs(elf)
    python = rigs()
    firmware_ms = watchdog_stop_ms(firmware, timeout_ms)
    python_ms = watchdog_stop_ms(python, timeout_ms)
    assert timeout_ms < firmware_ms <= timeout_ms + CONTROL_PERIOD_MS + 2
    assert firmware_ms == python_ms
    assert firmware.session.status()["watchdog_stops"] == 1


def garbage(seed, count):
    """count random bytes, then malformed frames of every kind the decoder rejects."""
    rnd = random.Random(seed)
    data = bytearray(rnd.getrandbits(8) for _ in range(count))
    good = framing.encode_frame(m.COMMAND, 7, m.BY_NAME["PING"].msg_id)
    bad_crc = bytearray(good)
    bad_crc[2] ^= 0x10
    data += b"\x00" + bytes(bad_crc) + b"\x00"
    data += bytes([0x41] * 80) + b"\x00"                              # oversize
    data += b"\x02\x01\x00"                                          # short
    data += b"\x00" + framing.encode_frame(m.COMMAND, 8, 0x3E)         # unknown id
    data += b"\x00" + framing.encode_frame(m.COMMAND, 9, m.BY_NAME["MOVE"].msg_id, b"\x01")
    data += b"\x00" + framing.encode_frame(m.COMMAND, 10, m.BY_NAME["PING"].msg_id,
                                           version=m.PROTOCOL_VERSION + 1)
    data += b"\x00" + framing.encode_frame(m.REPLY, 11, m.BY_NAME["PING"].msg_id)  # wrong kind
    return bytes(data + b"\x00")


def feed_garbage(rig, data):
    twin = rig.twin
    twin.write(data)
    # the UART's pace, 10 bits a byte at 115200 (the firmware's 117,647), and a margin
    twin.run_ms(len(data) * 10 * 1000 // 115200 + 500)
    twin.read()
    rig.port.reset_input_buffer()


def test_random_bytes_and_malformed_frames_leave_the_firmware_running(rigs, elf):
    """10^5 random bytes and one malformed frame of each kind: no watchdog
    reset, the stack paint above static RAM untouched, PING still answered,
    and STATUS's error counters those of the Python brain fed the same bytes."""
    data = garbage(20261217, 10 ** 5)
    firmware = rigs(elf)
    python = rigs()
    feed_garbage(firmware, data)
    feed_garbage(python, data)
    assert firmware.request("PING")[0] == python.request("PING")[0] == "ACK"
    brain = firmware.twin.brain
    assert brain.resets == 0
    stack = brain.stack()
    assert stack["stack_headroom_bytes"] > 0, stack
    counters = ("crc_errors", "other_errors", "nacks_sent", "frames_ok", "last_error")
    got = firmware.session.status()
    want = python.session.status()
    assert {k: got[k] for k in counters} == {k: want[k] for k in counters}
    # ...and those of shared/'s decoder run over the garbage alone (the
    # session's own frames decode clean)
    decoder = framing.FrameDecoder()
    decoder.feed(data)
    crc = decoder.counts[framing.REJECT_CRC]
    assert (got["crc_errors"], got["other_errors"]) == (crc, decoder.rejects - crc)
    assert crc > 20 and decoder.rejects - crc > 200


def out_of_range_requests():
    for spec in m.SPECS:
        if spec.kind != m.COMMAND or spec.name == "HELLO":
            continue
        for index, field in enumerate(spec.fields):
            name, fmt, low, high = field
            bits = 8 * {"B": 1, "b": 1, "H": 2, "h": 2, "I": 4, "i": 4}[fmt]
            signed = fmt.islower()
            lowest = -(1 << (bits - 1)) if signed else 0
            highest = (1 << (bits - 1)) - 1 if signed else (1 << bits) - 1
            for bad in (low - 1, high + 1):
                if lowest <= bad <= highest:
                    yield spec, index, bad


def test_out_of_range_commands_get_their_nacks(rigs, elf):
    """Every field beyond its range (where the wire type can carry it):
    NACK value out of range naming the field, as the Python brain answers."""
    firmware = rigs(elf)
    python = rigs()
    cases = list(out_of_range_requests())
    assert len(cases) > 20
    for spec, index, bad in cases:
        values = [max(f[2], min(f[3], 1 if f[2] <= 1 <= f[3] else f[2])) for f in spec.fields]
        if spec.name == "HEARTBEAT" and index == 1:
            values[0] = SESSION_ID
        values[index] = bad
        got = firmware.request(spec.name, tuple(values))
        assert got == python.request(spec.name, tuple(values)), (spec.name, index, bad)
        assert got[0] == "NACK" and got[1][:2] == (m.ERR_OUT_OF_RANGE, index), (spec.name, got)
    assert firmware.request("PING")[0] == "ACK"


def test_a_reset_mid_session_is_noticed_and_the_session_comes_back(rigs, elf, monkeypatch):
    """The harness resets the AVR while the robot moves: the motors are 0
    from the reset on, the next motion command is NACKed no-session, the
    Session says HELLO again and the command then runs."""
    def on_twin_time(rig):
        # The Session tells a reboot from another host's HELLO by the robot's
        # uptime: against one it saw since its HELLO (none here before the
        # reset), else against the time since that HELLO on the session's
        # clock: here the twin's (the co-simulation runs ~15x faster than the wall).
        rig.session.clock = rig.clock
    rig = rigs(elf, auto_reconnect=True, before_open=on_twin_time)
    rig.session.move(1000, 200)
    twin = rig.twin
    twin.run_ms(200)                          # within the watchdog's 250 ms
    assert twin.brain.left_pwm > 0
    twin.brain.power_on(twin.now_ms)
    pwms = []
    for _ in range(400):                      # through the boot (~136 ms) and beyond
        twin.run_ms(1)
        pwms.append((twin.brain.left_pwm, twin.brain.right_pwm))
    assert set(pwms) == {(0, 0)}
    assert twin.brain.sim.harness_resets == 1
    status = rig.session.status()
    assert status["state_name"] == "IDLE" and status["uptime_ms"] < 400
    rig.session.move(50, 200)
    assert any("the robot reset" in event for event in rig.session.events)
    assert rig.wait_idle()["state_name"] == "IDLE"


def test_the_cli_runs_the_firmware_and_names_what_is_missing(elf, tmp_path):
    script = tmp_path / "s.txt"
    script.write_text("f 200\nwait\nstatus\n")
    trace = tmp_path / "t.csv"
    result = run_alex(["twin", "--firmware", str(elf), "--script", str(script), "--trace",
                       str(trace)], timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "state IDLE" in result.stdout and len(trace.read_text().splitlines()) > 50
    for args, words in (
            (["--firmware", str(tmp_path / "none.elf")], ["none.elf", "make -C firmware_arduino"]),
            (["--firmware", str(script)], ["not an ELF"]),
            (["--firmware", str(elf), "--structure", "single"], ["--structure", "compiled in"]),
            (["--firmware", str(elf), "--baud", "57600"], ["--baud", "115200"])):
        result = run_alex(["twin", *args, "--script", "-"], stdin="ping\n", timeout=60)
        assert result.returncode == 2, result.stdout + result.stderr
        assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
        assert all(w in result.stderr for w in words), result.stderr


def test_compare_runs_on_the_firmware_measure_what_the_python_brain_does(elf):
    """`alex compare --firmware`: one run per configuration kind through the
    protocol on the ELF gives compare.py's metrics of the Python brain, all
    but the simulated time (the boot and the UART start the MOVE later)."""
    from host.apps import compare, compare_firmware
    fuzzy = compare.Configuration("per_wheel", "fuzzy_pid", "seed",
                                  compare.build_gains(compare.seed_base(), "fuzzy_pid"))
    for configuration, kind, cseed in ((compare.default_configuration(), "bumps", 3),
                                       (fuzzy, "up", 1)):
        python = compare.run_course(configuration, kind, cseed)
        firmware = compare_firmware.run_course(configuration, kind, cseed, 200, elf)
        assert firmware.pop("late_ticks") == 0
        assert firmware.pop("sim_ms") > python.pop("sim_ms")
        assert firmware == python
    result = run_alex(["compare", "--courses", "1", "--firmware", str(elf) + ".missing"])
    assert result.returncode == 2 and "no such file" in result.stderr
    assert "Traceback" not in result.stderr


def test_the_lockstep_counts_every_edge_before_the_firmware_reads_its_encoders(elf):
    """At every step the firmware's own encoder counters (hal/encoders.cpp)
    hold the plant's counts exactly, in both directions, the PWMs decoded
    from the timers and pins are the brain's, and every control tick's pass
    wrote the motors before the step's PWM was read."""
    from host.sim.avr.firmware_layout import elf_symbol
    rig = Rig(elf, course="bumps", seed=5)
    try:
        brain = rig.twin.brain
        counters = [elf_symbol(elf, "_ZN8alex_halL%d%s_countE" % (len(w) + 6, w))
                    for w in ("left", "right")]
        assert None not in counters
        seen = []
        decoded = []
        original = brain.step

        def step(now_ms, left_ticks, right_ticks):
            original(now_ms, left_ticks, right_ticks)
            seen.append(((left_ticks, right_ticks),
                         tuple(brain.sim.read_int(a - 0x800000, 4, signed=True)
                               for a, _ in counters)))
            # the PWM decoded from the timers and pins is the brain's own
            decoded.append(((brain.left_pwm, brain.right_pwm),
                            (brain.field("left_pwm"), brain.field("right_pwm"))))
        brain.step = step
        rig.session.move(400, 300)
        rig.wait_idle()
        rig.session.turn(-120, 180)
        rig.wait_idle()
        assert len(seen) > 2000
        assert all(plant == firmware for plant, firmware in seen)
        assert all(pins == memory for pins, memory in decoded)
        assert {p[0] > 0 for p, _ in decoded} == {True, False}
        assert any(p[1] < 0 for p, _ in decoded)            # reverse decoded too
        rights = [plant[1] for plant, _ in seen]
        # forward, then the right wheel backs in the right turn
        assert max(rights) > 300 and rights[-1] < max(rights) - 50
        assert brain.late_ticks == 0
    finally:
        rig.close()


def test_the_same_elf_script_and_seed_give_a_byte_identical_trace(elf, tmp_path):
    script = tmp_path / "s.txt"
    script.write_text("goto LB\nwait\nf 200\nwait\n")
    traces = []
    for name in ("a", "b"):
        trace = tmp_path / (name + ".csv")
        result = run_alex(["twin", "--firmware", str(elf), "--script", str(script), "--course",
                           "maze", "--seed", "4", "--trace", str(trace)], timeout=120)
        assert result.returncode == 0, result.stderr
        traces.append(trace.read_bytes())
    assert traces[0] == traces[1] and len(traces[0].splitlines()) > 300


def test_alex_console_drives_the_firmware_over_a_real_pty(elf, tmp_path):
    """`alex twin --firmware ELF --pty`, paced to the wall clock (2x here),
    driven by `alex console` as a real Uno would be."""
    import signal
    import sys
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    twin = subprocess.Popen([sys.executable, "-m", "host", "twin", "--firmware", str(elf),
                             "--pty", "--speed", "2"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=str(REPO_ROOT), env=env)
    try:
        from test_peer import readline_within
        path = readline_within(twin.stdout, 30)
        assert path.startswith("/dev/") and " " not in path, twin.stderr.read()
        script = tmp_path / "drive.txt"
        script.write_text("version\nf 200\nwait 20\nstatus\n")
        result = run_alex(["console", path, "--script", str(script)], timeout=90)
        if result.returncode != 0:  # what both ends said
            twin.send_signal(signal.SIGTERM)
            twin.wait(timeout=20)
            pytest.fail("the console: %s%s\nthe twin: %s" % (result.stdout, result.stderr,
                                                            twin.stderr.read()))
        assert "state IDLE" in result.stdout
        ticks = result.stdout.split("ticks L ")[1].split()
        assert abs(int(ticks[0]) - round(200 * 192 / (math.pi * 65))) <= 1
    finally:
        twin.send_signal(signal.SIGTERM)
        assert twin.wait(timeout=20) == 0
    result = run_alex(["twin", "--firmware", str(elf), "--pty", "-v"], timeout=30)
    assert result.returncode == 2 and "-v" in result.stderr and "Traceback" not in result.stderr


def test_the_rescue_mission_on_the_firmware_is_the_python_brains(elf):
    """`alex demo --firmware`: the whole mission (ten legs over the maze, the
    cards read at the stops) gives the Python brain's summary, to the mm."""
    from host.apps.mission import run_mission
    python = run_mission(0, "maze")
    firmware = run_mission(0, "maze", firmware=str(elf))
    assert (python.pop("brain"), firmware.pop("brain")) == ("python", "firmware")
    assert firmware == python
    assert firmware["victims_found_correct"] == firmware["victims_expected"] > 0
