"""`alex twin`'s files (issue 18, items 5, 9, 10, 11): the trace is opened
only after every input is read and checked, never onto an input and not
over a file without --force; every input read is bounded; what a user can
get wrong is one named line and exit 2; SAVE's EEPROM write follows nothing
planted beside the file.

Most cases run the CLI in this process (host.cli.main), which is fast; the
/dev/zero ones run it in a child whose address space is capped, so a reader
that is not bounded fails there quickly (MemoryError) instead of filling
this machine's memory."""
import io
import os
import resource
import subprocess
import sys

import pytest

from conftest import REPO_ROOT, alex_main, one_error_line
from host.sim.eeprom_file import file_writer
from shared.drive import settings_image

SCRIPT = "ping\nstatus\n"
COURSE = "[[segment]]\nstart_mm = 100\nlength_mm = 300\nslope_deg = 3\n"
PARAMS = "[motor]\nresistance_ohm = 5.5\n"
INPUTS = ("--script", "--params", "--course", "--eeprom", "--firmware")


def make_inputs(tmp_path):
    files = {"--script": tmp_path / "mission.txt", "--params": tmp_path / "robot.toml",
             "--course": tmp_path / "ramp.toml", "--eeprom": tmp_path / "uno.eeprom",
             "--firmware": tmp_path / "alex.elf"}
    files["--script"].write_text(SCRIPT)
    files["--params"].write_text(PARAMS)
    files["--course"].write_text(COURSE)
    files["--eeprom"].write_bytes(b"\xff" * settings_image.EEPROM_BYTES)
    files["--firmware"].write_bytes(b"\x7fELF not really")
    return files


def contents(files):
    return {name: path.read_bytes() for name, path in files.items()}


def alias(path, how):
    """Another name for the file at path."""
    if how == "same name":
        return path
    other = path.parent / ("%s-%s.csv" % (path.stem, how.replace(" ", "-")))
    if how == "symlink":
        os.symlink(path, other)
    elif how == "hard link":
        os.link(path, other)
    else:                                   # a roundabout spelling of the same path
        (path.parent / "sub").mkdir()
        other = path.parent / "sub" / ".." / path.name
    return other


@pytest.mark.parametrize("how", ["same name", "symlink", "hard link", "roundabout"])
@pytest.mark.parametrize("option", INPUTS)
def test_the_trace_is_never_an_input_even_with_force(tmp_path, capsys, option, how):
    """--params P --trace P emptied P and ran on the defaults; the same with
    --script, --course, --eeprom and --firmware files."""
    files = make_inputs(tmp_path)
    before = contents(files)
    trace = alias(files[option], how)
    args = ["twin", "--script", str(files["--script"]), "--trace", str(trace)]
    if option != "--script":
        args += [option, str(files[option])]
    for force in ([], ["--force"]):
        code, out, err = alex_main(capsys, *args, *force)
        assert contents(files) == before
        assert code == 2 and out == ""
        assert one_error_line(err) == (
            "cannot write the trace %s: it is the %s file, which this command reads: writing "
            "it would destroy it; choose another name" % (trace, option))


@pytest.mark.parametrize("option, make, clue", [
    ("--course", lambda d: str(d / "missing.toml"), "no course"),
    ("--params", lambda d: str(d / "missing.toml"), "cannot read the twin parameter file"),
    ("--params", lambda d: write(d / "bad.toml", "[motor]\nmass = 1\n"), "unknown key"),
    ("--params", lambda d: write(d / "dt.toml", "[sim]\ndt_s = 0.0005\n"), "dt_s"),
    ("--course", lambda d: write(d / "c.toml", b"name = '\xff'\n"), "not UTF-8"),
    ("--eeprom", lambda d: write(d / "e.bin", b"\x00" * 10), "holds 10 bytes"),
])
def test_a_bad_input_leaves_an_existing_trace_as_it_was(tmp_path, capsys, option, make, clue):
    trace = tmp_path / "run.csv"
    trace.write_text("the last run\n")
    script = write(tmp_path / "s.txt", SCRIPT)
    for force in ([], ["--force"]):     # without --force the trace is refused first
        code, out, err = alex_main(capsys, "twin", "--script", script, "--trace", str(trace),
                              option, make(tmp_path), *force)
        assert trace.read_text() == "the last run\n"
        assert code == 2 and out == "" and (clue if force else "--force") in one_error_line(err)


def write(path, data):
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data)
    return str(path)


def test_an_existing_trace_needs_force(tmp_path, capsys):
    script = write(tmp_path / "s.txt", SCRIPT)
    trace = tmp_path / "run.csv"
    trace.write_text("the last run\n")
    code, out, err = alex_main(capsys, "twin", "--script", script, "--trace", str(trace))
    assert code == 2 and out == ""
    assert one_error_line(err) == (
        "cannot write the trace %s: it exists and would be overwritten: pass --force to "
        "replace it, or choose another name" % trace)
    assert trace.read_text() == "the last run\n"
    assert alex_main(capsys, "twin", "--script", script, "--trace", str(trace), "--force")[0] == 0
    assert trace.read_text().startswith("time_ms,state,")
    empty = tmp_path / "empty.csv"
    empty.write_text("")                            # nothing to lose: no --force needed
    assert alex_main(capsys, "twin", "--script", script, "--trace", str(empty))[0] == 0
    made = tmp_path / "new" / "folder" / "run.csv"  # missing folders are made
    assert alex_main(capsys, "twin", "--script", script, "--trace", str(made))[0] == 0
    assert made.read_text().startswith("time_ms,state,")


# -- item 10: bounded reads ------------------------------------------------------

def _capped():
    resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))


def run_capped(args, stdin):
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    with open(stdin, "rb") as source:
        return subprocess.run([sys.executable, "-m", "host", *args], stdin=source,
                              capture_output=True, text=True, timeout=60, cwd=str(REPO_ROOT),
                              env=env, preexec_fn=_capped)


@pytest.mark.parametrize("args, stdin, clue", [
    (["--script", "/dev/zero"], os.devnull, "cannot read the script /dev/zero: it is not a "
                                            "regular file"),
    (["--script", "-"], "/dev/zero", "cannot read the script from stdin: it is larger than"),
    (["--script", "-", "--params", "/dev/zero"], os.devnull,
     "cannot read the twin parameter file /dev/zero: it is not a regular file"),
    (["--script", "-", "--course", "/dev/zero"], os.devnull,
     "cannot read the course file /dev/zero: it is not a regular file"),
])
def test_dev_zero_as_an_input_is_refused_not_read_until_memory_runs_out(args, stdin, clue):
    result = run_capped(["twin", *args], stdin)
    assert result.returncode == 2 and one_error_line(result.stderr).startswith(clue)


@pytest.mark.parametrize("option", ["--script", "--params", "--course"])
def test_a_huge_input_file_is_refused_by_size(tmp_path, capsys, option):
    big = tmp_path / "big"
    with open(big, "wb") as handle:
        handle.truncate(3 << 20)            # sparse: 3 MB of zeros
    script = write(tmp_path / "s.txt", SCRIPT)
    args = ["twin", "--script", str(big)] if option == "--script" else \
        ["twin", "--script", script, option, str(big)]
    code, _out, err = alex_main(capsys, *args)
    assert code == 2 and "larger than 1048576 bytes" in one_error_line(err)


# -- item 11: named errors, not tracebacks ---------------------------------------------

@pytest.mark.parametrize("option, what", [("--params", "twin parameter file"),
                                          ("--course", "course file")])
def test_a_file_that_is_not_utf8_is_one_line(tmp_path, capsys, option, what):
    path = write(tmp_path / "x.toml", b"# ok\nname = 'caf\xe9'\n")
    script = write(tmp_path / "s.txt", SCRIPT)
    code, _out, err = alex_main(capsys, "twin", "--script", script, option, path)
    assert code == 2
    assert one_error_line(err) == ("the %s %s is not UTF-8 text (byte 0xe9 on line 2): is it "
                                   "the right file?" % (what, path))


@pytest.mark.parametrize("dt_s", [1e-5, 0.0005, 0.000999])
def test_a_dt_s_inside_its_documented_range_but_not_the_twins_is_one_line(tmp_path, capsys,
                                                                          dt_s):
    params = write(tmp_path / "p.toml", "[sim]\ndt_s = %r\n" % dt_s)
    script = write(tmp_path / "s.txt", SCRIPT)
    code, _out, err = alex_main(capsys, "twin", "--script", script, "--params", params)
    assert code == 2
    assert one_error_line(err).startswith("%s: [sim] dt_s = %g: the twin steps the plant in "
                                          "lockstep with the brain, 1 ms a step, so it needs "
                                          "dt_s = 0.001" % (params, dt_s))


@pytest.mark.parametrize("text, ran", [("ping\n", ["ping"]),
                                       # ~11 kB of rows: the trace fails during the wait
                                       ("f 500\nwait\nping\n", ["f 500", "wait"])])
def test_a_trace_that_cannot_be_written_is_one_line_and_ends_the_run(tmp_path, capsys, text,
                                                                     ran):
    script = write(tmp_path / "s.txt", text)
    code, out, err = alex_main(capsys, "twin", "--script", script, "--trace", "/dev/full")
    assert code == 2
    assert one_error_line(err) == "cannot write the trace /dev/full: No space left on device"
    assert [line[2:] for line in out.splitlines() if line.startswith("> ")] == ran


# -- item 9: SAVE's write -----------------------------------------------------------------

def test_save_follows_no_symlink_planted_at_the_old_temporary_name(tmp_path, capsys):
    """The EEPROM writer wrote FILE.tmp<pid> and renamed it: a symlink planted
    there sent SAVE's bytes into its target. It now writes as the calibration
    does (device.files.write_replacing: a fresh mkstemp file)."""
    eeprom = tmp_path / "uno.eeprom"
    victim = tmp_path / "victim"
    victim.write_bytes(b"precious")
    planted = tmp_path / ("uno.eeprom.tmp%d" % os.getpid())
    os.symlink(victim, planted)
    storage = bytearray(b"\x5a" * settings_image.EEPROM_BYTES)
    log = io.StringIO()
    file_writer(str(eeprom), storage, log=log)(0, b"\x5a")
    assert log.getvalue() == "" and eeprom.read_bytes() == bytes(storage)
    assert victim.read_bytes() == b"precious"
    # through the CLI (in this process, so the pid is the planted one's)
    eeprom.unlink()
    script = write(tmp_path / "s.txt", "gains set kp_f=9\nsave\n")
    code, _out, err = alex_main(capsys, "twin", "--script", script, "--eeprom", str(eeprom))
    assert code == 0, err
    assert victim.read_bytes() == b"precious"
    assert len(eeprom.read_bytes()) == settings_image.EEPROM_BYTES
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["uno.eeprom", "victim", planted.name, "s.txt"])       # no temporary left behind


def test_save_through_a_symlinked_eeprom_file_updates_its_target(tmp_path):
    target = tmp_path / "boards" / "uno.eeprom"
    target.parent.mkdir()
    target.write_bytes(b"\xff" * settings_image.EEPROM_BYTES)
    link = tmp_path / "uno.eeprom"
    os.symlink(target, link)
    storage = bytearray(b"\x11" * settings_image.EEPROM_BYTES)
    file_writer(str(link), storage, log=io.StringIO())(0, b"\x11")
    assert link.is_symlink() and target.read_bytes() == bytes(storage)
