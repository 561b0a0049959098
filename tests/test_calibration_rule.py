"""One rule for which calibration the sensor commands use (issue 11, item
13; docs/color.md "Which calibration"), and device.run's small ones (14)."""
import json
import os
import time

import pytest

from conftest import run_alex
from device.calibration import (Calibration, default_path, save_calibration,
                                sensor_calibration)
from shared.errors import ConfigError


def isolated_env(tmp_path, **extra):
    env = {"HOME": str(tmp_path / "home"), "XDG_CONFIG_HOME": str(tmp_path / "config"),
           "ALEX_COLOR_CALIBRATION": "", "ALEX_CONFIG": str(tmp_path / "no-config.toml"),
           "ALEX_HAL": "sim"}
    env.update(extra)
    return env


def write_calibration(path):
    os.makedirs(os.path.dirname(str(path)), exist_ok=True)
    save_calibration(Calibration((120.0, 130.5, 160.0, 400.0),
                                 (19600.0, 24400.0, 29400.0, 73000.0)), str(path))


def read_one(tmp_path, env, *args):
    return run_alex(["color", "read", "--hal", "sim", *args], env=env)


def test_read_uses_the_default_file_and_the_variable(tmp_path):
    env = isolated_env(tmp_path)
    bare = read_one(tmp_path, env)
    assert bare.returncode == 0, bare.stderr
    assert "normalised" not in json.loads(bare.stdout)       # no calibration: Tab 4.1 as is
    write_calibration(tmp_path / "config" / "alex" / "color_calibration.toml")
    default = read_one(tmp_path, env)
    assert default.returncode == 0 and "normalised" in json.loads(default.stdout)
    other = tmp_path / "other.toml"
    write_calibration(other)
    (tmp_path / "config" / "alex" / "color_calibration.toml").write_text("corrupt [")
    by_variable = read_one(tmp_path, isolated_env(tmp_path, ALEX_COLOR_CALIBRATION=str(other)))
    assert by_variable.returncode == 0 and "normalised" in json.loads(by_variable.stdout)


def test_a_corrupt_default_file_is_an_error_everywhere(tmp_path, monkeypatch):
    env = isolated_env(tmp_path)
    path = tmp_path / "config" / "alex" / "color_calibration.toml"
    os.makedirs(str(path.parent))
    path.write_text("this is [not toml\n")
    for args in (["color", "read", "--hal", "sim"],
                 ["color", "learn", "red", "--hal", "sim", "--distances", "2"]):
        result = run_alex(args, env=env, stdin="\n")
        assert result.returncode == 2 and str(path) in result.stderr, args
        assert "corrupt" in result.stderr and "Traceback" not in result.stderr
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    assert default_path() == str(path)
    with pytest.raises(ConfigError, match="corrupt"):
        sensor_calibration()
    from device.color_service import make_color_service       # the console's `color`
    with pytest.raises(ConfigError, match="corrupt"):
        make_color_service(hal_name="sim")


def test_a_missing_option_file_is_an_error_a_missing_default_is_not(tmp_path, monkeypatch):
    monkeypatch.setenv("ALEX_COLOR_CALIBRATION", str(tmp_path / "not-yet.toml"))
    assert sensor_calibration() is None          # the variable moves the default file
    (tmp_path / "not-yet.toml").write_text("[broken\n")
    with pytest.raises(ConfigError, match="corrupt"):
        sensor_calibration()
    monkeypatch.setenv("ALEX_COLOR_CALIBRATION", "")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    assert sensor_calibration() is None
    with pytest.raises(ConfigError, match="missing"):
        sensor_calibration(str(tmp_path / "missing.toml"))


def test_device_run_refuses_a_corrupt_calibration(tmp_path):
    import subprocess
    import sys
    from conftest import REPO_ROOT
    bad = tmp_path / "bad.toml"
    bad.write_text("[dark\n")
    env = dict(os.environ, **isolated_env(tmp_path, ALEX_COLOR_CALIBRATION=str(bad)))
    env["PYTHONPATH"] = str(REPO_ROOT)
    result = subprocess.run([sys.executable, "-m", "device.run", "--count", "1"], env=env,
                            capture_output=True, text=True, timeout=60, cwd=str(REPO_ROOT))
    assert result.returncode == 2 and "corrupt" in result.stderr


def test_device_run_count_1_does_not_wait_out_a_period(tmp_path):
    import subprocess
    import sys
    from conftest import REPO_ROOT
    env = dict(os.environ, **isolated_env(tmp_path))
    env["PYTHONPATH"] = str(REPO_ROOT)
    started = time.monotonic()
    result = subprocess.run([sys.executable, "-m", "device.run", "--count", "1", "--period-ms",
                             "30000"], env=env, capture_output=True, text=True, timeout=60,
                            cwd=str(REPO_ROOT))
    assert result.returncode == 0, result.stderr
    assert len(result.stdout.splitlines()) == 1
    assert time.monotonic() - started < 20
    too_long = subprocess.run([sys.executable, "-m", "device.run", "--period-ms", "99999999"],
                              env=env, capture_output=True, text=True, timeout=60,
                              cwd=str(REPO_ROOT))
    assert too_long.returncode == 2 and "at most" in too_long.stderr


def test_the_sim_scene_options_are_in_the_help():
    result = run_alex(["color", "read", "--help"])
    assert "--sim-color" in result.stdout and "--sim-distance-cm" in result.stdout
