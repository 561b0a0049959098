"""Output that cannot be written is one line and a non-zero exit (issue 11,
item 12); console --record /dev/full is in test_console_record.py."""
import os

import pytest

from conftest import REPO_ROOT, run_alex, require_module


def run_to_dev_full(args, stdin=""):
    import subprocess
    import sys
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    with open("/dev/full", "w") as full:
        return subprocess.run([sys.executable, "-m", "host", *args], input=stdin, stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=60, cwd=str(REPO_ROOT),
                              env=env)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full here")
@pytest.mark.parametrize("args, stdin", [
    (["fuzzy", "export"], ""),
    (["fuzzy", "eval"], '{"E": 0, "EC": 0}\n'),
    (["fuzzy", "surface"], ""),
    (["color", "classify"], '{"r": 252, "g": 399, "b": 258}\n'),
    (["--help"], ""),
    (["console", "alexpeer://"], "ping\n"),
])
def test_stdout_to_a_full_device_is_one_line_and_exit_1(args, stdin):
    result = run_to_dev_full(args, stdin)
    assert result.returncode == 1, result.stderr
    assert result.stderr.strip().splitlines()[-1] == \
        "alex: error: cannot write to stdout: No space left on device"
    assert "Traceback" not in result.stderr and "Exception ignored" not in result.stderr


def test_surface_out_on_a_file_is_refused_before_the_tables(tmp_path):
    existing = tmp_path / "exists"
    existing.write_text("keep me")
    result = run_alex(["fuzzy", "surface", "--out", str(existing)])
    assert result.returncode == 2 and "is a file, not a directory" in result.stderr
    assert result.stdout == "" and existing.read_text() == "keep me"


def test_a_png_path_that_is_a_directory_is_one_line(tmp_path):
    require_module("matplotlib")
    (tmp_path / "seed-fuzzy-pid-dKp.png").mkdir()
    result = run_alex(["fuzzy", "surface", "--out", str(tmp_path)], timeout=120)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "seed-fuzzy-pid-dKp.png: it is a directory" in result.stderr


def test_a_broken_pipe_is_still_quiet():
    import subprocess
    import sys
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.Popen([sys.executable, "-m", "host", "fuzzy", "export"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=str(REPO_ROOT),
                            env=env)
    proc.stdout.close()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0 and b"Traceback" not in err
