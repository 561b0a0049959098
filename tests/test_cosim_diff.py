"""The differential test: the same console script on the same course and seed,
once with the Python brain and once with the firmware ELF in simavr
(`alex twin --script` with and without --firmware, in process). The traces'
first nine columns (time_ms, state, left_ticks, right_ticks, left_pwm,
right_pwm, x_mm, y_mm, heading_mdeg) must agree row for row, exactly: the
tolerance is 0 (docs/twin.md, "The co-simulation", says why no tick can
shift), and the console prints the same replies.

22 scripts: all 8 setpoints, MOVE and TURN both ways, gain changes mid-run,
fuzzy-PID on and off, hills and a ramp, STOP mid-motion (on the flat and on
the ramp), open-loop drives (the commands that set the motors at once,
outside a control tick), the console's bring-up check (each wheel alone),
and SET_PARAMS and SAVE refused mid-motion then a SAVE at rest (the EEPROM
written byte by byte between watchdog feeds). About 1 s of wall time each.

Not here: a SET_PARAMS that is applied. Its reconfiguration takes the
firmware 7.3 ms in one loop pass (docs/benchmarks.md), so its reply can cross
a command slot of the lockstep and what follows starts a control period
later than on the Python brain, which answers at once: the every-command
test (test_cosim.py) covers its reply and its effect."""
import argparse
import contextlib
import io

import pytest

from test_cosim import build_sketch
from host.apps.script import BadScriptLine, run_script
from shared.protocol import messages as m

NINE = 9
SCRIPTS = [("goto_%s" % s, "flat", "goto %s\nwait\nstatus\n" % s) for s in m.SETPOINTS] + [
    ("forward_back", "flat", "f 500\nwait\nb 300 150\nwait\nstatus\n"),
    ("stop_mid_move", "flat", "f 600 250\nsleep 1.5\nstop\nsleep 0.3\nclear\nb 200\nwait\n"
     "status\n"),
    ("left_right", "flat", "l 90\nwait\nr 90 60\nwait\nstatus\n"),
    ("right_180_fast", "flat", "r 180 180\nwait\nl 45 30\nwait\n"),
    ("fuzzy_on", "flat", "gains set fuzzy=on\nf 500\nwait\nl 90\nwait\n"),
    ("fuzzy_on_off_mid_run", "flat",
     "gains set fuzzy=on\nf 900\nsleep 1.2\ngains set fuzzy=off\nwait\nstatus\n"),
    ("gains_mid_run", "flat",
     "f 800\nsleep 0.7\ngains set kp_f=16 kd_f=6\nwait\ngains set kp_a=10 ki_a=0.1\nr 120\n"
     "wait\n"),
    ("hills_fuzzy", "hills", "gains set fuzzy=on\nf 1500\nwait 30\nstatus\n"),
    ("hills_pid", "hills", "f 1500\nwait 30\ngoto LB\nwait\n"),
    ("ramp_up_fuzzy_stop", "up", "gains set fuzzy=on ke=2\nf 1200 250\nsleep 2\nstop\n"
     "sleep 0.3\nclear\nf 300\nwait\nstatus\n"),
    ("maze_route", "maze", "goto LF\nwait\ngoto R 200\nwait\ngoto B\nwait\n"),
    ("open_loop_stop_turn", "flat", "drive 150 150 0\nsleep 0.8\nstop\nsleep 0.2\nclear\n"
     "drive 100 -100 400\nsleep 0.6\nl 45\nwait\n"),
    ("bring_up_check", "flat", "check\ncheck right 200\nstatus\n"),
    # the two refusals make the script's exit code 1, on both brains
    ("settings_busy_then_save", "flat", "gains set kp_f=14\nf 600\nsleep 0.5\n"
     "params set track_um=150000\nsave\nwait\nsave\nl 90\nwait\nstatus\n"),
]
assert len(SCRIPTS) == 22
REFUSED = {"settings_busy_then_save": 2}     # a script's commands the robot refuses


@pytest.fixture(scope="module")
def elf():
    return build_sketch()


def run(tmp_path, name, course, text, firmware, seed=3):
    """(exit code, the trace's rows cut to the nine brain columns, stdout,
    stderr) of `alex twin --script` in process; a line that is no command
    ends the run as the CLI does (exit 2, its message on stderr)."""
    script = tmp_path / ("%s.txt" % name)
    script.write_text(text)
    trace = tmp_path / ("%s-%s.csv" % (name, "firmware" if firmware else "python"))
    # force: the generated test reuses one name for each of its cases
    args = argparse.Namespace(script=str(script), trace=str(trace), course=course, seed=seed,
                              params=None, structure=None, hold=None, baud=115200,
                              firmware=firmware, force=True)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = run_script(args)
        except BadScriptLine as error:
            code = 2
            print("alex: error: %s" % error, file=err)
    rows = [line.split(",")[:NINE] for line in trace.read_text().splitlines()]
    # the console's notes and errors, the trace's own file name aside, and the
    # firmware's late-tick count (0 in the summary, or the run had failed)
    err = err.getvalue().replace(str(trace), "TRACE").replace(", firmware late ticks 0\n", "\n")
    return code, rows, out.getvalue(), err


@pytest.mark.parametrize("name,course,text", SCRIPTS, ids=[s[0] for s in SCRIPTS])
def test_the_firmware_and_the_python_brain_trace_alike(tmp_path, elf, name, course, text):
    code_py, python, out_py, err_py = run(tmp_path, name, course, text, None)
    code_fw, firmware, out_fw, err_fw = run(tmp_path, name, course, text, str(elf))
    assert code_py == (1 if name in REFUSED else 0), out_py + err_py
    assert err_py.count("not allowed") == REFUSED.get(name, 0), err_py
    assert python[0] == firmware[0]
    assert len(python) > 100
    moving = [r for r in python[1:] if int(r[1]) in m.MOTION_STATES and (r[4], r[5]) != ("0", "0")]
    assert len(moving) > 20                 # the script drives the robot: a real comparison
    for i, (want, got) in enumerate(zip(python, firmware)):
        assert got == want, "row %d differs: python %s firmware %s" % (i, want, got)
    assert len(firmware) == len(python)
    assert (code_fw, out_fw, err_fw) == (code_py, out_py, err_py)
