"""SAVE from the operator's side: the console's `save` and its status line,
Session.save(), the twin's EEPROM surviving a reset of the virtual board, and
`alex twin --eeprom FILE` keeping it across runs (bad files refused by name)."""
import struct

from conftest import run_alex, transcript
from shared.drive import config
from shared.drive import identity
from shared.drive import settings_image as si
from shared.protocol import messages as m

from host.link.session import Session
from host.sim.build import make_twin
from host.sim.sim_port import SimTimePort

SAVED = "saved: the robot boots on these gains and parameters"


def replies(stdout):
    return dict(transcript(stdout))


def test_save_acks_when_idle_and_is_refused_while_moving(tmp_path):
    path = tmp_path / "s.txt"
    path.write_text("gains set kp_f=9\nsave\nf 300\nsave\nwait\nsave\nstatus\nhelp save\n")
    result = run_alex(["console", "alexpeer://", "--script", str(path)])
    assert result.returncode == 1, result.stdout + result.stderr   # the refused save
    pairs = transcript(result.stdout)
    assert [lines for command, lines in pairs if command == "save"] == [[SAVED], [], [SAVED]]
    assert result.stderr.strip().splitlines() == [
        "SAVE NACKed: not allowed in this state [robot MOVING]; stop the motion first"]
    status = replies(result.stdout)["status"]
    assert status[2] == "settings at boot: %s" % m.SETTINGS_NAMES[m.SETTINGS_DEFAULTS]
    assert "save: store the gains and parameters in use" in result.stdout


def twin_session(twin):
    return Session(port=SimTimePort(twin), heartbeat_s=0, boot_wait_s=0, timeout_s=1.0,
                   retries=1, auto_reconnect=False, session_id=1)


def test_the_twins_eeprom_survives_a_reset_of_the_virtual_board():
    twin = make_twin()
    with twin_session(twin) as robot:
        assert robot.status()["settings"] == m.SETTINGS_DEFAULTS
        robot.set_gains(kp_f=9.0, kd_a=2.5)
        robot.set_params(track_um=150000)
        saved_gains, saved_params = robot.gains_raw(), robot.params()
        robot.save()
        robot.set_gains(kp_f=3.0)                 # not saved: lost at the reset
        twin.brain.power_on(twin.now_ms)          # the board resets (host/sim/realtime.py)
        status = robot.status()                   # GET_STATUS works in session 0
        assert status["uptime_ms"] < 50
        assert status["settings"] == m.SETTINGS_LOADED
        assert status["settings_name"] == m.SETTINGS_NAMES[m.SETTINGS_LOADED]
        assert robot.gains_raw() == saved_gains and robot.params() == saved_params


def test_eeprom_file_keeps_saved_settings_across_runs_and_reports_a_bad_image(tmp_path):
    eeprom = tmp_path / "uno.eeprom"
    first = run_alex(["twin", "--script", "-", "--eeprom", str(eeprom)],
                     stdin="status\ngains set kp_f=9 ki_a=0.375\nparams set track_um=150000\nsave\n")
    assert first.returncode == 0, first.stdout + first.stderr
    assert replies(first.stdout)["status"][2] == "settings at boot: defaults (no saved image)"
    data = eeprom.read_bytes()
    assert len(data) == si.EEPROM_BYTES
    gains, params = si.decode(si.read_image(data))
    assert gains.kp_f_q16 == 9 << 16 and gains.ki_a_q16 == 24576
    assert params.track_um == 150000
    assert not list(tmp_path.glob("*.tmp*"))   # the atomic write left no temporary behind

    second = run_alex(["twin", "--script", "-", "--eeprom", str(eeprom)], stdin="status\nparams\n")
    assert second.returncode == 0, second.stdout + second.stderr
    reply = replies(second.stdout)
    assert reply["status"][2] == "settings at boot: the saved image"
    assert "track_um 150000" in reply["params"][0]

    damaged = bytearray(data)
    damaged[si.IMAGE_ADDRESS + si.GAINS_OFFSET] ^= 0x01
    eeprom.write_bytes(bytes(damaged))
    third = run_alex(["twin", "--script", "-", "--eeprom", str(eeprom)], stdin="status\nparams\n")
    assert third.returncode == 0, third.stdout + third.stderr
    reply = replies(third.stdout)
    assert reply["status"][2] == "settings at boot: defaults (the saved image was rejected)"
    assert "track_um %d" % config.DEFAULT_PARAMS.track_um in reply["params"][0]
    # booting never writes the settings image; it counts the boot in the
    # identity record (shared/drive/identity.py), drawn at the first run's HELLO
    after = eeprom.read_bytes()
    assert si.read_image(after) == si.read_image(damaged)
    assert identity.read(after)[1] == identity.read(damaged)[1] + 1


def test_a_bad_eeprom_file_is_one_named_line_and_is_left_alone(tmp_path):
    short = tmp_path / "short.bin"
    short.write_bytes(b"\x00" * 100)
    cases = [
        (short, "it holds 100 bytes; an EEPROM file holds exactly 1024"),
        (tmp_path, "it is a directory"),
        (tmp_path / "no" / "such.bin", "no such directory"),
    ]
    long = tmp_path / "long.bin"
    long.write_bytes(b"\xff" * 4096)
    cases.append((long, "it holds more than 1024 bytes"))
    for path, message in cases:
        result = run_alex(["twin", "--script", "-", "--eeprom", str(path)], stdin="save\n")
        assert result.returncode == 2, (path, result.stdout, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("alex: error: cannot use ") \
            and message in lines[0], (path, result.stderr)
        assert "Traceback" not in result.stderr and result.stdout == ""
    assert short.read_bytes() == b"\x00" * 100 and long.read_bytes() == b"\xff" * 4096
    assert not (tmp_path / "no").exists()


def test_the_eeprom_file_is_the_whole_eeprom_with_the_image_at_its_address(tmp_path):
    eeprom = tmp_path / "e.bin"
    result = run_alex(["twin", "--script", "-", "--eeprom", str(eeprom)], stdin="save\n")
    assert result.returncode == 0, result.stderr
    data = eeprom.read_bytes()
    image = si.encode(config.DEFAULT_GAINS, config.DEFAULT_PARAMS)
    assert data[si.IMAGE_ADDRESS:si.IMAGE_ADDRESS + si.IMAGE_BYTES] == image
    assert identity.read(data)[1] == 0               # the id drawn at this run's HELLO
    rest = bytearray(data)
    rest[identity.IDENTITY_ADDRESS:identity.IDENTITY_ADDRESS + identity.IDENTITY_BYTES] = \
        b"\xff" * identity.IDENTITY_BYTES
    assert set(rest[:si.IMAGE_ADDRESS] + rest[si.IMAGE_ADDRESS + si.IMAGE_BYTES:]) == {0xFF}
    assert struct.unpack_from("<H", data, si.IMAGE_ADDRESS + 2)[0] == si.LAYOUT_VERSION


def test_a_save_after_an_unnoticed_reset_stores_what_the_host_had_set():
    """SAVE needs a session: on a board that reset, it is NACKed 'no session',
    the host says HELLO, restores its gains and parameters, and only then
    saves, so the defaults never overwrite the settings it meant to keep."""
    twin = make_twin()
    with twin_session(twin) as robot:
        robot.set_gains(kp_f=7.5)
        robot.set_params(pwm_deadband=42)
        twin.brain.power_on(twin.now_ms)          # a reset the host has not seen yet
        robot.save()
        assert robot.link_stats()["resets_detected"] == 1
    gains, params = si.decode(si.read_image(twin.brain.robot.storage))
    assert gains.kp_f_q16 == int(7.5 * 65536) and params.pwm_deadband == 42
