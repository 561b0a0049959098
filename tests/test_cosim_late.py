"""A late control tick of the firmware in the co-simulation is an error, not a
counter (issue 17): host/sim/avr/firmware_brain.py raises LateTickError, naming
the twin time and the cause, unless the caller asks to count
(FirmwareBrain(elf, late="count"), `alex twin --late-ticks count`); `alex
twin --firmware` prints the count in its summary.

The late ticks here are provoked: the lockstep's window made smaller than the
firmware's control tick (monkeypatched), or the lockstep's bookkeeping fed a
tick by hand."""
import argparse
import contextlib
import io

import pytest

from conftest import run_alex
from host.sim.avr import firmware_brain
from host.sim.avr.firmware_brain import FirmwareBrain, LateTickError
from host.sim.avr.firmware_pins import FirmwareBrainError
from host.apps.script import run_script
from shared.errors import AlexError
from test_cosim import build_sketch

MOVE_SCRIPT = "f 300\nwait\nstatus\n"
SHORT_WINDOW = 1800     # cycles: longer than an idle control tick, shorter than a moving one


@pytest.fixture(scope="module")
def elf():
    return build_sketch()


def script_args(tmp_path, text, elf, late_ticks="fail"):
    script = tmp_path / "s.txt"
    script.write_text(text)
    return argparse.Namespace(script=str(script), trace=None, course="flat", seed=3,
                              params=None, structure=None, hold=None, baud=115200,
                              firmware=str(elf), late_ticks=late_ticks)


def run_quiet(args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = run_script(args)
    return code, out.getvalue(), err.getvalue()


def test_late_tick_error_is_a_named_alex_error():
    error = LateTickError(1230, "the control tick ran 13000 cycles")
    assert isinstance(error, FirmwareBrainError) and isinstance(error, AlexError)
    assert (error.time_ms, error.cause) == (1230, "the control tick ran 13000 cycles")
    assert str(error) == "late control tick at twin time 1230 ms: the control tick ran " \
                         "13000 cycles"


def test_a_window_shorter_than_the_control_tick_fails_the_run_naming_time_and_cause(
        elf, tmp_path, monkeypatch):
    # a moving control tick takes ~2,700 cycles with PID to its motors' write,
    # an idle one ~550
    monkeypatch.setattr(firmware_brain, "TICK_WINDOW_CYCLES", SHORT_WINDOW)
    with pytest.raises(LateTickError) as caught:
        run_quiet(script_args(tmp_path, MOVE_SCRIPT, elf))
    error = caught.value
    assert error.time_ms > 0 and error.time_ms % 10 == 0      # a control tick's ms
    assert "the control tick ran" in error.cause
    took = int(error.cause.split("the control tick ran ")[1].split()[0])
    assert took > SHORT_WINDOW - firmware_brain.MOTOR_WRITE_CYCLES
    assert "late control tick at twin time %d ms" % error.time_ms in str(error)


def test_counting_instead_goes_on_and_the_summary_says_how_many(elf, tmp_path, monkeypatch):
    monkeypatch.setattr(firmware_brain, "TICK_WINDOW_CYCLES", SHORT_WINDOW)
    code, out, err = run_quiet(script_args(tmp_path, MOVE_SCRIPT, elf, late_ticks="count"))
    assert "state IDLE" in out                                # the script ran to its end
    count = int(err.split("firmware late ticks ")[1].split()[0])
    assert count > 10                                         # every moving control tick
    assert "first at " in err and "the control tick ran" in err
    assert code == 1                                          # counted, still a failure


def test_the_cli_summary_prints_the_late_tick_count(elf):
    result = run_alex(["twin", "--firmware", str(elf), "--script", "-"], stdin=MOVE_SCRIPT)
    assert result.returncode == 0, result.stderr
    assert "firmware late ticks 0" in result.stderr
    python = run_alex(["twin", "--script", "-"], stdin=MOVE_SCRIPT)
    assert python.returncode == 0 and "late ticks" not in python.stderr


class Bookkeeping(FirmwareBrain):
    """The lockstep's checks without simavr: windows and ticks set by hand."""

    def __init__(self, late="raise"):       # no ELF: only the bookkeeping's fields
        self.late = late
        self.late_ticks = 0
        self.late_causes = []
        self.failure = None
        self._control_due_ms = None
        self._control_ran_ms = None
        self._write_ms = None
        self._tick_high_since = None
        self._rise_window = None

    def tick(self, ms, rose, took):
        """A control tick of window ms (t_k = 16000 * ms) rising `rose` cycles
        into the ms and running `took` cycles."""
        start = 16000 * ms
        self._window = self._rise_window = (ms, start, start + firmware_brain.TICK_WINDOW_CYCLES)
        self._check_control_tick(start + rose, start + rose + took)


def test_a_tick_that_starts_behind_a_long_command_is_named_so():
    brain = Bookkeeping()
    brain.tick(10, 300, 5000)                                # on time
    with pytest.raises(LateTickError) as caught:
        brain.tick(20, 9000, 3000)
    assert caught.value.time_ms == 20
    assert "reached robot.tick() 9000 cycles into its ms" in caught.value.cause
    with pytest.raises(LateTickError):                       # the lockstep stays broken
        brain.step(21, 0, 0)


def test_a_control_tick_that_does_not_run_in_its_ms_is_late():
    brain = Bookkeeping(late="count")
    brain.tick(10, 300, 5000)
    brain._write_ms = 12
    brain._check_due(19)
    brain._check_due(20)                                     # due at 20: none ran
    assert brain.late_ticks == 1
    assert brain.late_causes[0][0] == 20
    assert "no control tick ran" in brain.late_causes[0][1]
    assert "the host's last bytes went in at ms 12" in brain.late_causes[0][1]
    brain.tick(27, 300, 5000)                                # it ran later: counted once
    assert brain.late_ticks == 1
    brain.tick(37, 300, 5000)
    brain.tick(48, 300, 5000)                                # due at 47
    assert brain.late_ticks == 2 and "due at ms 47 ran at ms 48" in brain.late_causes[1][1]


def test_late_must_be_raise_or_count(elf):
    with pytest.raises(ValueError):
        FirmwareBrain(elf, late="ignore")


def test_the_pty_twin_says_the_late_tick_count_when_it_stops(elf):
    import os
    import signal
    import subprocess
    import sys
    from conftest import REPO_ROOT
    from test_peer import readline_within
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    twin = subprocess.Popen([sys.executable, "-m", "host", "twin", "--firmware", str(elf),
                             "--pty"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=str(REPO_ROOT), env=env)
    try:
        assert readline_within(twin.stdout, 30).startswith("/dev/")
    finally:
        twin.send_signal(signal.SIGTERM)
        code = twin.wait(timeout=20)
    stderr = twin.stderr.read()
    assert code == 0, stderr
    assert "twin: stopped after " in stderr and "firmware late ticks 0" in stderr, stderr
