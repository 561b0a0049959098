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


def test_a_file_that_is_not_utf8_is_named_not_a_traceback(tmp_path):
    path = tmp_path / "latin1.toml"
    good = tomlite.dumps(sample_calibration().to_toml_data())
    path.write_bytes(good.encode() + b"# caf\xe9 \xff\xfe\n")     # invalid UTF-8, real bytes
    with pytest.raises(ConfigError) as info:
        load_calibration(str(path))
    assert str(path) in str(info.value) and "UTF-8" in str(info.value)


def corrupted(section, key, value):
    data = sample_calibration().to_toml_data()
    target = data
    for part in section.split("."):
        target = target[part]
    target[key] = value
    return data


@pytest.mark.parametrize("section, key, value", [
    ("calibration", "scaling_percent", float("nan")),
    ("calibration", "scaling_percent", float("inf")),
    ("calibration", "scaling_percent", 10**400),
    ("calibration", "scaling_percent", 37),
    ("calibration", "white_distance_cm", float("nan")),
    ("calibration", "white_distance_cm", -2.0),
    ("calibration", "white_distance_cm", 0.0),
    ("calibration", "date", 20261212),
    ("dark", "g_hz", float("-inf")),
    ("dark", "g_hz", -5.0),
    ("white", "b_hz", float("inf")),
    ("white", "clear_hz", float("nan")),
    ("colors.red", "distance_cm", "far"),
    ("colors.red", "distance_cm", [2.0, float("nan")]),
    ("colors.red", "distance_cm", [2.0, "8"]),
    ("colors.red", "r_hz", [float("inf"), 3969.8]),
    ("colors.red", "g_hz", 10**400),
])
def test_corrupt_values_are_named_by_file_and_field(tmp_path, section, key, value):
    path = tmp_path / "bad_value.toml"
    huge = isinstance(value, int) and value > 10**300        # too big for a float
    text = tomlite.dumps(corrupted(section, key, 424242 if huge else value))
    path.write_text(text.replace("424242", str(value)) if huge else text)
    with pytest.raises(ConfigError) as info:
        load_calibration(str(path))
    assert str(path) in str(info.value) and key in str(info.value)


def test_the_sample_file_itself_loads(tmp_path):
    """The corruptions above start from a file that is fine as it is."""
    path = tmp_path / "fine.toml"
    path.write_text(tomlite.dumps(sample_calibration().to_toml_data()))
    assert load_calibration(str(path)).learnt["red"][0][3] == 2.0


def test_an_output_under_a_file_is_an_error_naming_it(tmp_path):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    path = str(blocker / "cal.toml")
    with pytest.raises(ConfigError) as info:
        save_calibration(sample_calibration(), path)
    assert path in str(info.value) and "not a directory" in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_an_output_that_is_a_directory_is_refused_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "adir"
    target.mkdir()
    with pytest.raises(ConfigError) as info:
        save_calibration(sample_calibration(), str(target))
    assert str(target) in str(info.value) and "directory" in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir"] and not list(target.iterdir())


def test_a_failed_write_removes_its_temporary(tmp_path, monkeypatch):
    import os
    path = str(tmp_path / "cal.toml")

    def refuse(src, dst):
        raise PermissionError(13, "Permission denied")
    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(ConfigError) as info:
        save_calibration(sample_calibration(), path)
    assert path in str(info.value) and "Permission denied" in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_unmakeable_parent_directory_is_an_error_not_ignored(tmp_path, monkeypatch):
    import os

    def refuse(path, *mode):
        raise PermissionError(13, "Permission denied")
    monkeypatch.setattr(os, "mkdir", refuse)
    path = str(tmp_path / "new" / "cal.toml")
    with pytest.raises(ConfigError) as info:
        save_calibration(sample_calibration(), path)
    assert "new" in str(info.value) and "Permission denied" in str(info.value)


def test_adopted_learnt_colours_keep_their_calibrated_level():
    old = sample_calibration()
    new = Calibration((10.0, 10.0, 10.0, 40.0), (2 * 19600.0, 2 * 24400.0, 2 * 29400.0, 146000.0))
    assert new.adopt_learnt(old) == 1
    for before, after in zip(old.learnt["red"], new.learnt["red"]):
        assert after[3] == before[3]
        assert new.normalised(after[:3]) == pytest.approx(old.normalised(before[:3]), rel=1e-12)
