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
    from host import cli, fuzzy_cli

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
