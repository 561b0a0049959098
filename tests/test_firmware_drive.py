"""The C++ port of the drive brain and the robot (firmware_arduino/alex/src/
soft_double.h, drive_geometry.h, profile.h, motor_output.h, odometry.h,
drive_brain.h, robot.h and the generated drive_config.h) against shared/, under
the host g++ with AddressSanitizer and UBSan:
  * drive_config.h is not stale (tools/gen_firmware_drive.py --check);
  * the parts, differentially on many random inputs: IEEE double arithmetic
    against CPython's, the configuration's factors and refusals against
    DriveBrain.configure, the profile, motor output, odometry and its
    trigonometry against shared/drive/;
firmware_arduino/test/drive_host.cpp answers one request a line."""
import math
from fractions import Fraction
import random
import struct
import subprocess
import sys

import pytest

from conftest import REPO_ROOT, require_tool
from shared.drive import config
from shared.drive.brain import DriveBrain
from shared.drive.motor_output import MotorOutput
from shared.drive.odometry import Odometry, cos_q14, sin_q14, wrap_mdeg
from shared.drive.profile import TrapezoidProfile
from shared.errors import ConfigError
from shared.fixed import mantissa_shift, to_fixed

TEST_DIR = REPO_ROOT / "firmware_arduino" / "test"
FLAGS = ["-std=c++11", "-O1", "-g", "-Wall", "-Wextra", "-Werror",
         "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]


def test_generated_config_is_not_stale():
    result = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "gen_firmware_drive.py"),
                             "--check"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


def build_host(tmp_path_factory, name):
    gxx = require_tool("g++", "the host C++ compiler (apt-get install g++)")
    binary = tmp_path_factory.mktemp(name) / name
    build = subprocess.run([gxx, *FLAGS, "-o", str(binary), str(TEST_DIR / (name + ".cpp"))],
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr

    def run(lines, timeout=300):
        result = subprocess.run([str(binary)], input="\n".join(lines) + "\n",
                                capture_output=True, text=True, timeout=timeout)
        assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
        assert result.stderr == "", result.stderr[-3000:]
        return result.stdout.splitlines()
    return run


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    return build_host(tmp_path_factory, "drive_host")


def compare(out, expected, lines):
    assert len(out) == len(expected), (len(out), len(expected), out[-3:])
    bad = [(lines[i] if len(lines) == len(out) else "", out[i], expected[i])
           for i in range(len(out)) if out[i] != expected[i]]
    assert not bad, "%d mismatches, first: %r" % (len(bad), bad[:3])


# -- IEEE doubles, as CPython computes them ------------------------------------------
def bits(x):
    return "%016x" % struct.unpack("<Q", struct.pack("<d", x))[0]


def random_double(rng):
    """Positive normal doubles of the kinds the configuration forms: integers,
    ratios of integers (ties are likely in their products), and any magnitude."""
    roll = rng.random()
    if roll < 0.25:
        return float(rng.randint(1, 10 ** 7))
    if roll < 0.5:
        return rng.randint(1, 10 ** 6) / rng.choice((3.0, 7.0, 10.0, 1000.0, 1024.0, 360.0,
                                                      float(rng.randint(1, 20000))))
    if roll < 0.6:  # an exact binary fraction: sums and products tie often
        return math.ldexp(rng.randint(1, 1 << 20), rng.randint(-30, 10))
    return math.ldexp(rng.random() + 0.5, rng.randint(-60, 60))


def test_soft_double_arithmetic_matches_cpython_bit_for_bit(parts):
    rng = random.Random(11)
    lines, expected = [], []
    ties = 0
    for _ in range(30000):
        a, b = random_double(rng), random_double(rng)
        for op, value in (("DM", a * b), ("DD", a / b), ("DA", a + b)):
            lines.append("%s %s %s" % (op, bits(a), bits(b)))
            expected.append("D " + bits(value))
        ties += is_tie(Fraction(a) * Fraction(b), a * b) + is_tie(Fraction(a) + Fraction(b), a + b)
    compare(parts(lines), expected, lines)
    assert ties > 300  # round-half-even really decided many of them


def is_tie(exact, rounded):
    """Whether exact lies halfway between rounded and a neighbouring double."""
    if Fraction(rounded) == exact:
        return False
    for toward in (math.inf, -math.inf):
        if (Fraction(rounded) + Fraction(math.nextafter(rounded, toward))) / 2 == exact:
            return True
    return False


def test_soft_double_conversions_match_shared_fixed(parts):
    rng = random.Random(12)
    lines, expected = [], []
    for _ in range(20000):
        x = random_double(rng)
        if x > 2.0 ** 30:
            x = math.ldexp(x, -40)
        shift = rng.randint(0, 15)
        if x * 2 ** shift < 2 ** 30:
            lines.append("DT %s %d" % (bits(x), shift))
            expected.append("DT %d" % to_fixed(x, shift))
        half = math.floor(x) + 0.5 if rng.random() < 0.2 and x < 2 ** 30 else x
        lines.append("DR %s" % bits(half))
        expected.append("DR %d" % round(half))
        lines.append("DS %s 15 15" % bits(x))
        try:
            m, s = mantissa_shift(x, 15, 15)
            expected.append("DS %d %d" % (m, s))
        except ValueError:
            expected.append("DS -")
    compare(parts(lines), expected, lines)
    assert sum(1 for e in expected if e == "DS -") > 100
    assert sum(1 for line in lines if line.startswith("DR") and line.split()[1].endswith("0")) > 10


# -- the configuration's factors ------------------------------------------------------
def python_factors(d_um, track_um, tpr, accel, turn_accel):
    settings = config.DriveSettings(accel_mm_s2=accel, turn_accel_deg_s2=turn_accel)
    brain = DriveBrain(settings)
    try:
        brain.configure(config.DriveParams(d_um, track_um, tpr))
    except (ConfigError, ValueError):
        return "G -"
    g, o = brain.geometry, brain.odometry
    return "G " + " ".join(str(v) for v in (
        g.ticks_per_mm_m, g.ticks_per_mm_shift, g.ticks_per_deg_m, g.ticks_per_deg_shift,
        brain.move_speed_m, brain.move_speed_shift, brain.turn_speed_m, brain.turn_speed_shift,
        brain.move_accel_q10, brain.turn_accel_q10, o.um_per_tick_m, o.um_per_tick_shift,
        o.mdeg_per_diff_m, o.mdeg_per_diff_shift))


def test_configuration_factors_and_refusals_match_drive_brain(parts):
    rng = random.Random(13)
    cases = [(65000, 140000, 192, 600, 720)]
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
                    odometry.configure(d, t, tpr)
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
