""".fis files that once slipped past the loader (issue 11, items 7 and 11):
each is refused with the file:line message the loader gives elsewhere."""
import json

import pytest

from conftest import run_alex
from shared.fuzzy.engine_fixed import FixedEngine
from shared.fuzzy.fis import FisError, read_fis, write_fis
from shared.fuzzy.terms import FuzzyError
from shared.fuzzy_pid_rules import build_seed_system

SEED = write_fis(build_seed_system())


def first(text, old, new):
    assert old in text
    return text.replace(old, new, 1)


def line_of(text, needle):
    return text.splitlines().index(next(l for l in text.splitlines() if needle in l)) + 1


@pytest.mark.parametrize("old, new, clue", [
    ("[Input2]", "[Input\u00b2]", "no section name"),
    ("[Output1]", "[Output\u0661]", "no section name"),       # an Arabic-Indic digit
    ("MF3=", "MF\u00b3=", "no MF key"),
    ("Name='EC'", "Name='E'", "a second variable named 'E'"),
    ("Name='dKi'", "Name='E'", "a second variable named 'E'"),
    ("Range=[-3 3]", "Range=[0 1.7e308]", "within +-1e+100"),
    ("[-4 -3 -2]", "[-1e308 -3 -2]", "within +-1e+100"),
])
def test_a_bad_file_is_a_file_and_line_error(old, new, clue):
    text = first(SEED, old, new)
    with pytest.raises(FisError) as info:
        read_fis(text, "x.fis")
    assert str(info.value).startswith("x.fis:") and clue in str(info.value)
    assert str(info.value).split(":")[1].isdigit()


@pytest.mark.parametrize("old, new", [("[-4 -3 -2]", "[-1e100 -3 -2]"),
                                      ("Range=[-3 3]", "Range=[0 5e-324]")])
def test_what_only_the_fixed_path_cannot_hold_names_its_line(old, new, tmp_path):
    text = first(SEED, old, new)
    system = read_fis(text, "x.fis")        # the float path takes it
    with pytest.raises(FuzzyError) as info:
        FixedEngine(system)
    message = str(info.value)
    # the first set of Input1 is the one out of reach in both cases
    assert message.startswith("x.fis:%d: set 'NB'" % line_of(text, "MF1='NB'"))
    assert "fixed-point path" in message
    path = tmp_path / "x.fis"
    path.write_text(text)
    result = run_alex(["fuzzy", "eval", "--arith", "fixed", "--fis", str(path)],
                      stdin='{"E": 0, "EC": 0}\n')
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.startswith("alex: error: %s:" % path)


def test_a_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.fis"
    path.write_bytes(b"\xef\xbb\xbf" + SEED.encode())
    assert read_fis("\ufeff" + SEED).name == build_seed_system().name
    result = run_alex(["fuzzy", "eval", "--fis", str(path)], stdin='{"E": 0.5, "EC": 0}\n')
    assert result.returncode == 0, result.stderr
    assert set(json.loads(result.stdout)) == {"dKp", "dKi", "dKd"}


def test_a_huge_range_no_longer_prints_infinity_as_json(tmp_path):
    path = tmp_path / "big.fis"
    path.write_text(first(SEED, "Name='dKp'\nRange=[-3 3]", "Name='dKp'\nRange=[0 1.7e308]"))
    result = run_alex(["fuzzy", "eval", "--fis", str(path)], stdin='{"E": 0.5, "EC": 0}\n')
    assert result.returncode == 2 and "Infinity" not in result.stdout
    assert "within +-1e+100" in result.stderr and "Traceback" not in result.stderr


def test_a_non_finite_result_is_an_error_not_invalid_json(monkeypatch, capsys):
    from host import cli
    from host.cli import fuzzy as fuzzy_cli

    class Infinite:
        inputs = build_seed_system().inputs
        outputs = build_seed_system().outputs[:1]

        def evaluate(self, values, defuzz, points):
            return [float("inf")]
    monkeypatch.setitem(fuzzy_cli.BUILTINS, "seed-fuzzy-pid", lambda: Infinite())
    import io
    import sys
    monkeypatch.setattr(sys, "stdin", io.StringIO('{"E": 0, "EC": 0}\n'))
    assert cli.main(["fuzzy", "eval"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and "not a finite number" in captured.err


def insert_after(text, needle, line):
    """(text with line added right after the first line holding needle, the
    added line's number)."""
    lines = text.splitlines()
    at = lines.index(next(l for l in lines if needle in l)) + 1
    return "\n".join(lines[:at] + [line] + lines[at:]) + "\n", at + 1


@pytest.mark.parametrize("needle, extra, section, key", [
    ("Type='mamdani'", "Type='sugeno'", "System", "Type"),
    ("DefuzzMethod=", "DefuzzMethod='centroid'", "System", "DefuzzMethod"),
    ("Name='seed-fuzzy-pid'", "Name = 'other'", "System", "Name"),      # spaces are no way out
    ("Name='E'", "Range=[-5 5]", "Input1", "Range"),
    ("MF4='ZO':'trimf',[-1 0 1]", "MF4='ZO':'trimf',[-1 0.5 1]", "Input1", "MF4"),
    ("Name='dKd'", "NumMFs=7", "Output3", "NumMFs"),
])
def test_a_key_given_twice_in_a_section_names_both_lines(needle, extra, section, key):
    """Issue 18, item 8: the last one silently won (exit 0)."""
    text, _ = insert_after(SEED, needle, extra)
    lines = text.splitlines()
    start = lines.index("[%s]" % section) + 1
    end = next((n for n, l in enumerate(lines, 1) if n > start and l.startswith("[")), 10 ** 6)
    first_line, second = [n for n, l in enumerate(lines, 1)
                          if start < n < end and l.split("=")[0].strip() == key]
    with pytest.raises(FisError) as info:
        read_fis(text, "x.fis")
    assert str(info.value) == "x.fis:%d: [%s] has %s twice (lines %d and %d): keep one" % (
        second, section, key, first_line, second)


def test_a_section_given_twice_names_both_lines():
    text = SEED + "\n[System]\nType='sugeno'\n"
    second = len(text.splitlines()) - 1
    with pytest.raises(FisError) as info:
        read_fis(text, "x.fis")
    assert str(info.value) == ("x.fis:%d: a second [System] section (the first is at line 1): "
                               "merge them into one" % second)


def test_the_cli_refuses_a_duplicate_key_in_one_line(tmp_path, capsys):
    from host.cli import main
    path = tmp_path / "x.fis"
    path.write_text(insert_after(SEED, "Name='E'", "Range=[-5 5]")[0])
    assert main(["fuzzy", "eval", "--fis", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("alex: error: %s:" % path) and "has Range twice" in err
    assert len(err.splitlines()) == 1
