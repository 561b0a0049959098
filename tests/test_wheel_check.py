"""The console's bring-up check (host/console/wheel_check.py): each wheel driven alone,
and what the encoders counted read against the wiring table.

On the twin (in process, on simulated time) with the robot wired as
documented and with each kind of wiring mistake the twin's [wiring] table
can make; on the firmware in simavr, where flipping the flag the check names
in hal/pins.h and rebuilding makes the same miswired robot check right; the
verdict's branches one by one; and the check's own errors."""
import argparse
import contextlib
import io
import re
import shutil
import subprocess

import pytest

from conftest import REPO_ROOT
from test_cosim import build_sketch
from host.console import wheel_check
from host.sim.avr.firmware_pins import read_pin_map
from host.sim.params import load_params, with_overrides
from host.sim.plant import Plant
from host.apps.script import BadScriptLine, run_script
from host.console.wheel_check import WheelCount, verdict


def arduino_pin(avr_pin):
    """'PD5' -> 'D5', 'PB2' -> 'D10' (the Uno's labels)."""
    port, bit = avr_pin[1], int(avr_pin[2])
    return "D%d" % (bit if port == "D" else 8 + bit)


def test_the_wiring_table_is_hal_pins_h():
    pins = read_pin_map()
    for wheel, table in wheel_check.WIRING.items():
        side = wheel.upper()
        assert table == {"in1": arduino_pin(pins[side + "_IN1"]),
                         "in2": arduino_pin(pins[side + "_IN2"]),
                         "a": arduino_pin(pins[side + "_A"]),
                         "b": arduino_pin(pins[side + "_B"])}


def run_check(tmp_path, script="check\n", wiring=None, firmware=None):
    path = tmp_path / "check.txt"
    path.write_text(script)
    params = None
    if wiring:
        params = tmp_path / "wiring.toml"
        params.write_text("[wiring]\n" + "".join("%s = true\n" % key for key in wiring))
    args = argparse.Namespace(script=str(path), trace=None, course="flat", seed=1,
                              params=str(params) if params else None, structure=None,
                              hold=None, baud=115200,
                              firmware=str(firmware) if firmware else None)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = run_script(args)
    return code, out.getvalue(), err.getvalue()


def wheel_lines(out, wheel):
    """The verdict's lines for one wheel: its heading line and what follows."""
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(wheel + " wheel:"))
    end = next((i for i in range(start + 1, len(lines)) if not lines[i].startswith("  ")),
               len(lines))
    return "\n".join(lines[start:end])


def test_a_robot_wired_as_documented_checks_right(tmp_path):
    code, out, err = run_check(tmp_path)
    assert code == 0, err
    for wheel, other in (("left", "right"), ("right", "left")):
        text = wheel_lines(out, wheel)
        own = int(text.split("%s encoder " % wheel)[1].split()[0])
        assert own > 150, text                  # about a revolution: 192 ticks
        assert "its motor and encoder are right" in text
        assert "counted too" not in text and "swapped" not in text


@pytest.mark.parametrize("mistake, wheel, says", [
    ("left_encoder_reversed", "left", "flip LEFT_ENCODER_REVERSED in"),
    ("right_motor_reversed", "right", "flip RIGHT_MOTOR_REVERSED in"),
    ("encoders_swapped", "left", "swapped left for right"),
])
def test_each_wiring_mistake_is_named(tmp_path, mistake, wheel, says):
    code, out, err = run_check(tmp_path, wiring=[mistake])
    assert code == 0, err
    assert says in wheel_lines(out, wheel)
    other = "right" if wheel == "left" else "left"
    if mistake != "encoders_swapped":
        assert "its motor and encoder are right" in wheel_lines(out, other)


def test_both_reversed_counts_up_and_says_so(tmp_path):
    # the count cannot tell: it reads as right, with "if it turned backward" beside it
    code, out, _ = run_check(tmp_path, "check left\n",
                             wiring=["left_motor_reversed", "left_encoder_reversed"])
    text = wheel_lines(out, "left")
    assert code == 0 and "flip LEFT_MOTOR_REVERSED and LEFT_ENCODER_REVERSED in" in text
    assert "right wheel:" not in out            # `check left` drives the left wheel only


def test_the_check_refuses_a_moving_robot(tmp_path):
    code, out, err = run_check(tmp_path, "f 400\ncheck\nwait\nstatus\n")
    assert code == 1
    assert "check: the robot is MOVING: stop it first (stop), then check" in err
    assert "wheel:" not in out                  # nothing driven for it
    assert "state IDLE" in out                  # the console went on; the MOVE ended


@pytest.mark.parametrize("line, says", [
    ("check left 300", "the PWM must be within 1..255 (a forward drive), got 300"),
    ("check up", "check: the PWM must be"),
    ("check left right 100", "check [left|right] [PWM]"),
])
def test_a_bad_check_line_is_a_usage_error(tmp_path, line, says):
    with pytest.raises(BadScriptLine, match=re.escape(says)):
        run_check(tmp_path, line + "\n")


def verdict_text(own, other, end_state="IDLE", wheel="left"):
    return "\n".join(verdict(WheelCount(wheel, 120, 1000, own, other, end_state)))


def test_the_verdicts_branches():
    nothing = verdict_text(2, -1)
    assert "neither encoder counted" in nothing and "D5 and D6" in nothing \
        and "channel A on D2, B on D4" in nothing
    assert "swapped left for right" in verdict_text(3, 180)
    assert "counted too" in verdict_text(190, 40) and "counted too" not in verdict_text(190, 12)
    assert "flip RIGHT_ENCODER_REVERSED in" in verdict_text(-200, 0, wheel="right")
    assert "the drive ended STOPPED" in verdict_text(200, 0, "STOPPED")


def test_the_plants_wiring_flags():
    """A mistake in [wiring] changes what the Uno's pins see, not the physics."""
    def run(**wiring):
        plant = Plant(with_overrides(load_params(), {"wiring": wiring}))
        for _ in range(500):
            plant.step(150, 0)
        return plant.left_ticks, plant.right_ticks, plant.left_speed_rad_s
    left, right, speed = run()
    assert left > 50 and abs(right) < 10 and speed > 0
    assert run(left_encoder_reversed=True) == (-left, right, speed)
    assert run(encoders_swapped=True) == (right, left, speed)
    back = run(left_motor_reversed=True)
    assert back[0] < -50 and back[2] < 0


FLIPPED = {"LEFT_ENCODER_REVERSED": "left_encoder_reversed",
           "RIGHT_MOTOR_REVERSED": "right_motor_reversed"}


@pytest.fixture(scope="module")
def firmwares(tmp_path_factory):
    """The ELF as shipped, and one built with FLIPPED's flags true in pins.h."""
    shipped = build_sketch()
    copy = tmp_path_factory.mktemp("flipped") / "firmware_arduino"
    shutil.copytree(REPO_ROOT / "firmware_arduino", copy, ignore=shutil.ignore_patterns("build"))
    pins = copy / "alex" / "src" / "hal" / "pins.h"
    text = pins.read_text()
    for flag in FLIPPED:
        assert "%s = false;" % flag in text
        text = text.replace("%s = false;" % flag, "%s = true;" % flag)
    pins.write_text(text)
    built = subprocess.run(["make", "-C", str(copy)], capture_output=True, text=True,
                           timeout=600)
    assert built.returncode == 0, (built.stdout + built.stderr)[-3000:]
    return shipped, copy / "build" / "alex.elf", pins


def test_on_the_firmware_the_flag_the_check_names_undoes_the_mistake(tmp_path, firmwares,
                                                                     monkeypatch):
    shipped, flipped, flipped_pins = firmwares
    mistakes = list(FLIPPED.values())
    code, out, err = run_check(tmp_path, wiring=mistakes, firmware=shipped)
    assert code == 0, err
    assert "flip LEFT_ENCODER_REVERSED in" in wheel_lines(out, "left")
    assert "flip RIGHT_MOTOR_REVERSED in" in wheel_lines(out, "right")
    code, out, err = run_check(tmp_path, wiring=mistakes, firmware=flipped)
    assert code == 0, err
    for wheel in ("left", "right"):
        assert "its motor and encoder are right" in wheel_lines(out, wheel), out
    # the flags on a robot wired as documented: now they are the mistake
    code, out, err = run_check(tmp_path, firmware=flipped)
    assert "flip LEFT_ENCODER_REVERSED in" in wheel_lines(out, "left")
    assert "flip RIGHT_MOTOR_REVERSED in" in wheel_lines(out, "right")
    # The co-simulation takes only the pins' names from pins.h: its flags are
    # in the ELF. A pins.h flipped after the build changes nothing.
    import host.sim.avr.firmware_brain as firmware_brain
    monkeypatch.setattr(firmware_brain, "read_pin_map", lambda: read_pin_map(flipped_pins))
    code, out, err = run_check(tmp_path, firmware=shipped)
    for wheel in ("left", "right"):
        assert "its motor and encoder are right" in wheel_lines(out, wheel), out
