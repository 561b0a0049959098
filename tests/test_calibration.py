"""Calibration files: the TOML subset, round trips, and clear errors that name
the file when it is missing or corrupt."""
try:
    import tomllib
except ImportError:          # Python 3.10: the tomli backport (a project dependency)
    import tomli as tomllib

import pytest
from hypothesis import given, settings, strategies as st

from conftest import run_micropython
from device import tomlite
from device.calibration import Calibration, load_calibration, save_calibration
from shared.errors import ConfigError


def sample_calibration():
    cal = Calibration((120.0, 130.5, 160.0, 400.0), (19600.0, 24400.0, 29400.0, 73000.0),
                      date="2026-12-12")
    cal.learn("red", (10867.5, 4273.5, 5883.5), 2.0)
    cal.learn("red", (3969.8, 2506.3, 3876.7), 8.0)
    return cal


def test_round_trip_keeps_references_date_and_learnt_colours(tmp_path):
    path = str(tmp_path / "sub" / "cal.toml")
    save_calibration(sample_calibration(), path)
    loaded = load_calibration(path)
    assert loaded.dark_hz == (120.0, 130.5, 160.0, 400.0)
    assert loaded.white_hz == (19600.0, 24400.0, 29400.0, 73000.0)
    assert loaded.date == "2026-12-12"
    assert loaded.learnt["red"][1] == (3969.8, 2506.3, 3876.7, 8.0)
    assert tomllib.loads(open(path).read())["dark"]["g_hz"] == 130.5   # real TOML, too


def test_normalised_is_zero_at_dark_and_one_at_white():
    cal = sample_calibration()
    assert cal.normalised(cal.dark_hz) == (0.0, 0.0, 0.0, 0.0)
    assert cal.normalised(cal.white_hz) == (1.0, 1.0, 1.0, 1.0)


def test_missing_file_is_named(tmp_path):
    path = str(tmp_path / "nowhere.toml")
    with pytest.raises(ConfigError) as info:
        load_calibration(path)
    assert path in str(info.value) and "alex color calibrate" in str(info.value)


@pytest.mark.parametrize("text, clue", [
    ("[calibration\ndate = 1\n", "line 1"),
    ("[calibration]\ndate = \"2026\nscaling_percent = 20\n", "line 2"),
    ("[calibration]\nscaling_percent = 20\n[dark]\nr_hz = 1.0\n", "[white]"),
    ("[calibration]\nscaling_percent = 20\n[dark]\nr_hz = \"x\"\n[white]\n", "r_hz"),
    ("\x00\x01binary", "line 1"),
])
def test_corrupt_file_is_named_with_what_is_wrong(tmp_path, text, clue):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_calibration(str(path))
    assert str(path) in str(info.value) and clue in str(info.value)


def test_swapped_cards_are_refused(tmp_path):
    good = sample_calibration()
    with pytest.raises(ValueError):
        Calibration(good.white_hz, good.dark_hz)
    path = tmp_path / "swapped.toml"
    data = good.to_toml_data()
    data["dark"], data["white"] = data["white"], data["dark"]
    path.write_text(tomlite.dumps(data))
    with pytest.raises(ConfigError) as info:
        load_calibration(str(path))
    assert str(path) in str(info.value) and "brighter" in str(info.value)


SCALARS = st.one_of(st.booleans(), st.integers(-2**40, 2**40),
                    st.floats(allow_nan=False, allow_infinity=False, width=64),
                    st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=12))
KEYS = st.text("abcdefghijklmnopqrstuvwxyz_0123456789-", min_size=1, max_size=8)
VALUES = st.one_of(SCALARS, st.lists(st.floats(allow_nan=False, allow_infinity=False), max_size=5))


@settings(max_examples=80, deadline=None)
@given(st.dictionaries(KEYS, st.dictionaries(KEYS, VALUES, max_size=5), max_size=4))
def test_tomlite_writes_what_tomllib_and_tomlite_read_back(data):
    text = tomlite.dumps(data)
    assert tomllib.loads(text) == data
    assert tomlite.loads(text) == data


def test_tomlite_is_the_same_under_micropython(micropython):
    text = tomlite.dumps(sample_calibration().to_toml_data(), "a comment")
    script = ("from device import tomlite\n"
              "d = tomlite.loads(%r)\n"
              "print(d['white']['clear_hz'], d['colors']['red']['b_hz'], d['calibration']['date'])\n"
              "print(tomlite.loads(tomlite.dumps(d)) == d)\n" % text)
    result = run_micropython(micropython, script)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split("\n")[:2] == ["73000.0 [5883.5, 3876.7] 2026-12-12", "True"]
