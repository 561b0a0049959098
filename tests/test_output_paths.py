"""Output paths (issue 18, items 12 and 15): every command that writes a file
checks its path with host/output_path.py's one rule before its run, and a
--plot writes exactly the file it names.

The runs themselves are replaced by a stand-in that fails the test if it is
called (a refusal must come first) or returns at once (the file must be
written after it, into a folder the check let be missing)."""
import argparse
import json
import os

import pytest

from host.cli import firmware as firmware_cli
from conftest import alex_main, one_error_line
from host.output_path import OutputPathError, check_output_path, write_output
from host.apps import compare, mission, tune


def never(*args, **kwargs):
    raise AssertionError("the run started before its output path was checked")


@pytest.fixture
def places(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    elf = tmp_path / "alex.elf"
    elf.write_bytes(b"\x7fELF")
    return {"under a file": (str(blocker / "out.json"), "a-file is a file, not a folder"),
            "a directory": (str(tmp_path), "it is a directory"),
            "a folder name": (str(tmp_path / "new") + "/", "it names a folder"),
            "the ELF": (str(elf), "it is the --firmware file")}


# -- the rule itself --------------------------------------------------------------------

def test_the_rule(tmp_path):
    existing = tmp_path / "old.json"
    existing.write_text("{}")
    empty = tmp_path / "empty.json"
    empty.write_text("")
    link = tmp_path / "link.json"
    os.symlink(existing, link)
    dangling = tmp_path / "dangling.json"
    os.symlink(tmp_path / "later" / "x.json", dangling)
    ok = [(str(tmp_path / "new.json"), {}), (str(tmp_path / "a" / "b" / "c.json"), {}),
          (str(existing), {}), (str(existing), {"force": True}), (str(empty), {"force": False}),
          ("/dev/null", {"force": False}), (str(dangling), {})]
    for path, options in ok:
        assert check_output_path(path, "--json", **options) == path
    refused = [
        (str(tmp_path), {}, "it is a directory"),
        (str(existing), {"force": False}, "pass --force"),
        (str(link), {"force": False}, "pass --force"),
        (str(link), {"inputs": [("--course", str(existing))]}, "it is the --course file"),
        (str(tmp_path / "x.json"), {"outputs": [("--plot", str(tmp_path / "x.json"))]},
         "--plot writes that file too"),
        (str(existing / "x.json"), {}, "is a file, not a folder"),
        ("", {}, "--json needs a file name"),
    ]
    for path, options, clue in refused:
        with pytest.raises(OutputPathError) as info:
            check_output_path(path, "--json", **options)
        assert clue in str(info.value), (path, options)
    assert existing.read_text() == "{}" and not (tmp_path / "a").exists()   # checked, not made


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_a_folder_without_write_permission_is_refused(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(OutputPathError, match="not writable"):
            check_output_path(str(locked / "sub" / "x.json"), "--json")
    finally:
        locked.chmod(0o700)


def test_write_output_keeps_the_old_file_when_the_write_fails(tmp_path, monkeypatch):
    old = tmp_path / "r.json"
    old.write_text("the last result\n")
    import host.output_path as output_path

    def full(path, data):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(output_path, "write_replacing", full)
    with pytest.raises(OutputPathError, match="No space left on device"):
        write_output(str(old), "--json", "{}")
    assert old.read_text() == "the last result\n"


# -- item 15: every command checks before its run ---------------------------------------

COMMANDS = {
    "compare": ["compare", "--courses", "1", "--quiet", "--firmware", "ELF"],
    "tune relay": ["tune", "relay", "--axis", "forward"],
    "tune steps": ["tune", "steps", "--axis", "forward"],
    "tune metrics": ["tune", "metrics", "--axis", "forward", "--gains", "12,0.25,4"],
    "demo": ["demo", "--firmware", "ELF"],
}


@pytest.fixture
def no_runs(monkeypatch):
    for module, name in ((compare, "run_matrix"), (tune, "relay_test"), (tune, "four_step"),
                         (tune, "run_step"), (mission, "run_mission")):
        monkeypatch.setattr(module, name, never)
    from host.apps import compare_firmware
    monkeypatch.setattr(compare_firmware, "run_matrix", never)


@pytest.mark.parametrize("command, place", [
    (command, place) for command in sorted(COMMANDS)
    for place in ("under a file", "a directory", "a folder name", "the ELF")
    if place != "the ELF" or "ELF" in COMMANDS[command]])
def test_a_bad_json_path_is_refused_before_the_run(capsys, places, no_runs, command, place):
    path, clue = places[place]
    elf = places["the ELF"][0]
    args = [elf if word == "ELF" else word for word in COMMANDS[command]]
    code, out, err = alex_main(capsys, *args, "--json", path)
    assert code == 2 and out == ""
    assert clue in one_error_line(err)


def test_compare_json_into_a_missing_folder_is_written_after_the_run(tmp_path, capsys,
                                                                     monkeypatch):
    """It failed only after the whole run, and the matrix was lost."""
    result = {"tuned_gains": {"forward": [1, 2, 3], "steering": [4, 5, 6]}, "runs": []}
    monkeypatch.setattr(compare, "run_matrix", lambda *args, **kwargs: result)
    monkeypatch.setattr(compare, "format_table", lambda result: "TABLE")
    monkeypatch.setattr(compare, "format_per_course", lambda result: "PER COURSE")
    path = tmp_path / "results" / "2024" / "matrix.json"
    code, out, err = alex_main(capsys, "compare", "--courses", "1", "--quiet", "--json", str(path))
    assert code == 0, err
    assert json.loads(path.read_text()) == result and "TABLE" in out


def test_tune_json_into_a_missing_folder_is_written(tmp_path, capsys):
    path = tmp_path / "new" / "steps.json"
    code, _out, err = alex_main(capsys, "tune", "steps", "--axis", "forward", "--json", str(path))
    assert code == 0, err
    assert json.loads(path.read_text())["axis"] == "forward"


@pytest.mark.parametrize("place", ["under a file", "a directory", "the ELF"])
def test_cycles_checks_its_json_before_the_build_and_makes_its_folder(tmp_path, capsys,
                                                                      monkeypatch, places, place):
    ran = []

    class Cycles:
        @staticmethod
        def cycles_command(args):
            ran.append(os.path.isdir(os.path.dirname(args.json)))
            return 0
    monkeypatch.setattr(firmware_cli.importlib, "import_module", lambda name: Cycles)
    path, clue = places[place]
    code, out, err = alex_main(capsys, "firmware", "cycles", "--elf", places["the ELF"][0],
                          "--json", path)
    assert code == 2 and clue.replace("--firmware", "--elf") in one_error_line(err)
    assert ran == []
    fresh = tmp_path / "bench" / "cycles.json"
    assert firmware_cli._cycles(argparse.Namespace(json=str(fresh), elf=None)) == 0
    assert ran == [True]        # the folder was there for cycles.py's own check and write


# -- item 12: --plot paths -------------------------------------------------------------

@pytest.mark.parametrize("command", ["tune metrics", "demo"])
@pytest.mark.parametrize("name, clue", [
    ("curve.foo", "matplotlib writes no .foo files; end the name in one of "),
    ("curve.pgf", "matplotlib writes no .pgf files"),         # needs a TeX system
])
def test_a_plot_format_matplotlib_cannot_write_is_refused_before_the_run(
        tmp_path, capsys, no_runs, command, name, clue):
    path = tmp_path / name
    args = [word for word in COMMANDS[command] if word not in ("--firmware", "ELF")]
    code, out, err = alex_main(capsys, *args, "--plot", str(path))
    assert code == 2 and out == ""
    assert clue in one_error_line(err) and ".png" in err
    assert not list(tmp_path.iterdir())


def test_a_plot_and_a_json_on_one_file_are_refused(tmp_path, capsys, no_runs):
    path = str(tmp_path / "out.png")
    code, _out, err = alex_main(capsys, "demo", "--plot", path, "--json", path)
    assert code == 2 and "--plot writes that file too" in one_error_line(err)


METRICS = ["tune", "metrics", "--axis", "forward", "--gains", "12,0.25,4", "--distance", "40"]


def test_a_plot_without_an_extension_is_a_png_of_exactly_that_name(tmp_path, capsys):
    """matplotlib wrote X.png and the command said `wrote X`."""
    path = tmp_path / "curve"
    code, out, err = alex_main(capsys, *METRICS, "--plot", str(path))
    assert code == 0, err
    assert path.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["curve"]
    assert out.splitlines()[-1] == "wrote %s" % path
    svg = tmp_path / "curve.SVG"            # the extension names the format, in any case
    assert alex_main(capsys, *METRICS, "--plot", str(svg))[0] == 0
    assert b"<svg" in svg.read_bytes()[:500]


def test_a_plot_to_dev_full_is_one_line_and_makes_no_other_file(capsys):
    existed = os.path.lexists("/dev/full.png")
    try:
        code, _out, err = alex_main(capsys, *METRICS, "--plot", "/dev/full")
        assert code == 2
        assert one_error_line(err) == "cannot write the --plot file /dev/full: No space left on device"
        assert os.path.lexists("/dev/full.png") == existed
    finally:
        if not existed and os.path.lexists("/dev/full.png"):
            os.unlink("/dev/full.png")
