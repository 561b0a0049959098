"""Bad stdin is a line-numbered error with exit 2, never a traceback (issue
11, items 9 and 10)."""
import os
import subprocess
import sys

import pytest

from conftest import REPO_ROOT, run_alex
from shared.color import make_classifier


def run_bytes(args, data):
    env = dict(os.environ, PYTHONIOENCODING="utf-8")
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "host", *args], input=data, capture_output=True,
                          timeout=60, cwd=str(REPO_ROOT), env=env)


@pytest.mark.parametrize("args, data, clue", [
    (["fuzzy", "eval"], b'{"E": 0, "EC": 0}\n\xff\n', "stdin line 2 is not UTF-8"),
    (["color", "classify"], b"\xff\n", "stdin line 1 is not UTF-8"),
    (["color", "calibrate", "--hal", "sim", "--output", "/nonexistent-dir-alex/c.toml",
      "--samples", "1"], b"\xff\n", "the answer at the dark step is not UTF-8"),
    (["color", "classify"], b"{" + b" " * 70000 + b"}\n", "longer than"),
])
def test_stdin_that_is_not_utf8_text_is_one_line(args, data, clue):
    result = run_bytes(args, data)
    stderr = result.stderr.decode()
    assert result.returncode == 2, stderr
    assert clue in stderr and "Traceback" not in stderr
    assert stderr.startswith("alex: error: ")


def test_a_calibrate_answer_that_is_not_utf8_writes_nothing(tmp_path):
    path = tmp_path / "c.toml"
    result = run_bytes(["color", "calibrate", "--hal", "sim", "--output", str(path),
                        "--samples", "1"], b"\n\xff\n")
    assert result.returncode == 2 and "white step" in result.stderr.decode()
    assert not path.exists()


@pytest.mark.parametrize("line, clue", [
    ('{"r": 1e-320, "g": 399, "b": 258}', "too short a period"),
    ("[" * 10000, "nested too deeply"),
    ("[" * 100000, "longer than"),
])
def test_classify_refuses_what_once_was_a_traceback(line, clue):
    result = run_alex(["color", "classify"], stdin=line + "\n")
    assert result.returncode == 2, result.stderr
    assert "line 1" in result.stderr and clue in result.stderr
    assert "Traceback" not in result.stderr


def test_parse_line_names_deep_nesting_whatever_its_length():
    from host.cli.color import parse_line
    from shared.errors import AlexError
    with pytest.raises(AlexError, match="line 7: nested too deeply"):
        parse_line("[" * 100000, 7, "us")


@pytest.mark.parametrize("hz", [(float("inf"), 399.0, 258.0), (1e300, 1e300, 1e300),
                                (1e-300, 1e-300, 1e-300)])
def test_the_classifier_says_unknown_when_every_likelihood_underflows(hz):
    result = make_classifier("default").classify_hz(*hz)
    assert result.color == "unknown"
