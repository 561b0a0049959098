"""Every file read is bounded and a non-regular file is refused (issue 11,
item 8); an unreadable $ALEX_CONFIG is an error (item 13); a script line
`EOF` is not the end of the script (item 14)."""
import os

import pytest

from conftest import pongs, run_alex
from device.files import read_small_file
from device.hal import configured_backend
from shared.errors import ConfigError

CASES = [
    (["fuzzy", "eval", "--fis", "/dev/zero"], None),
    (["color", "classify", "--calibration", "/dev/zero"], None),
    (["color", "read", "--hal", "sim", "--calibration", "/dev/zero"], None),
    (["color", "read"], {"ALEX_CONFIG": "/dev/zero"}),
    (["console", "alexpeer://", "--script", "/dev/zero"], None),
]


@pytest.mark.parametrize("args, env", CASES)
def test_dev_zero_is_refused_quickly_not_read_forever(args, env):
    result = run_alex(args, stdin="{}\n", env=env, timeout=30)
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith("alex: error: ") and "Traceback" not in result.stderr
    assert len(result.stderr.splitlines()) == 1


def test_a_huge_regular_file_is_refused_by_size(tmp_path):
    big = tmp_path / "big.fis"
    with open(big, "wb") as handle:
        handle.truncate(3 << 20)          # sparse: 3 MB of zeros
    result = run_alex(["fuzzy", "eval", "--fis", str(big)], stdin="{}\n")
    assert result.returncode == 2 and "larger than" in result.stderr
    with pytest.raises(OSError) as info:
        read_small_file(str(big), "thing", 1 << 20)
    assert "larger than" in str(info.value)
    with pytest.raises(OSError) as info:
        read_small_file(str(tmp_path), "thing", 10)
    assert "directory" in str(info.value)


def test_an_unreadable_config_is_an_error_but_a_missing_one_is_not(tmp_path):
    assert configured_backend(str(tmp_path / "none.toml")) is None
    assert configured_backend(str(tmp_path / "none" / "alex.toml")) is None
    with pytest.raises(ConfigError, match="cannot be read"):
        configured_backend(str(tmp_path))          # a directory
    with pytest.raises(ConfigError, match="cannot be read"):
        configured_backend("/dev/zero")
    result = run_alex(["color", "read"], env={"ALEX_CONFIG": str(tmp_path)})
    assert result.returncode == 2 and "ALEX_CONFIG" in result.stderr


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads any file")
def test_a_config_without_read_permission_is_an_error(tmp_path):
    config = tmp_path / "alex.toml"
    config.write_text('[hal]\nbackend = "sim"\n')
    config.chmod(0)
    with pytest.raises(ConfigError, match="cannot be read"):
        configured_backend(str(config))


def test_a_script_line_eof_is_a_mistake_not_the_end(tmp_path):
    script = tmp_path / "s.txt"
    script.write_text("ping\nEOF\nping\n")
    result = run_alex(["console", "alexpeer://", "--script", str(script)])
    assert result.returncode == 1
    answered = [("ping", True), ("EOF", False), ("ping", True)]
    assert pongs(result.stdout) == answered
    assert "unknown command 'EOF'" in result.stderr
    piped = run_alex(["console", "alexpeer://"], stdin="ping\nEOF\nping\n")
    assert piped.returncode == 1 and pongs(piped.stdout) == answered
