"""MATLAB .fis import and export: round trips and errors with line numbers."""
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzy_strategies import inputs_for, systems
from shared.fuzzy.fis import FisError, read_fis, write_fis
from shared.fuzzy_pid_rules import build_seed_system

SEED_FIS = write_fis(build_seed_system())


@settings(max_examples=100, deadline=None)
@given(systems().flatmap(lambda s: st.tuples(st.just(s), st.lists(inputs_for(s), min_size=1,
                                                                   max_size=5))))
def test_fis_round_trip_reproduces_the_same_outputs(case):
    system, samples = case
    again = read_fis(write_fis(system))
    assert write_fis(again) == write_fis(system)
    for values in samples:
        for defuzz in ("exact", "discrete"):
            assert again.evaluate(list(values), defuzz) == system.evaluate(list(values), defuzz)


def test_seed_export_has_the_matlab_sections():
    assert SEED_FIS.startswith("[System]\nName='seed-fuzzy-pid'\nType='mamdani'")
    assert "NumRules=49" in SEED_FIS and "[Output3]\nName='dKd'" in SEED_FIS
    assert "\n1 1, 7 1 5 (1) : 1\n" in SEED_FIS   # NB NB -> dKp PB, dKi NB, dKd PS


def line_of(text, fragment):
    return text[:text.index(fragment)].count("\n") + 1


@pytest.mark.parametrize("old, new, reason", [
    ("'ZO':'trimf',[-1 0 1]", "'ZO':'gaussmf',[-1 0 1]", "unknown membership function type"),
    ("'ZO':'trimf',[-1 0 1]", "'ZO':'trimf',[-1 0]", "needs 3 parameters"),
    ("1 1, 7 1 5 (1) : 1", "1 9, 7 1 5 (1) : 1", "input 'EC' has no set 9"),
    ("1 1, 7 1 5 (1) : 1", "1 1, 7 1 8 (1) : 1", "output 'dKd' has no set 8"),
    ("1 1, 7 1 5 (1) : 1", "1 1 7 1 5 : 1", "a rule line reads"),
    ("AndMethod='min'", "AndMethod='prod'", "not supported"),
    ("Range=[-3 3]", "Range=[-3]", "Range needs 2 numbers"),
])
def test_bad_fis_lines_name_the_line_and_the_reason(old, new, reason):
    bad = SEED_FIS.replace(old, new, 1)
    with pytest.raises(FisError) as caught:
        read_fis(bad, "bad.fis")
    message = str(caught.value)
    assert reason in message
    assert f"bad.fis:{line_of(bad, new)}:" in message


def test_a_file_that_is_not_fis_is_refused():
    with pytest.raises(FisError, match="x.fis:1: text before the first"):
        read_fis("hello\n", "x.fis")
    with pytest.raises(FisError, match="no \\[System\\] section"):
        read_fis("[Input1]\nName='x'\n", "x.fis")
    with pytest.raises(FisError, match="Type 'sugeno' is not supported"):
        read_fis(SEED_FIS.replace("Type='mamdani'", "Type='sugeno'"), "x.fis")
