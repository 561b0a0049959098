"""`alex fuzzy eval | export | surface` through the real CLI."""
import json

import pytest

from conftest import run_alex, require_module
from shared.fuzzy_pid_rules import build_seed_system

SEED = build_seed_system()


@pytest.mark.parametrize("arith", ["float", "fixed"])
@pytest.mark.parametrize("defuzz", ["exact", "discrete"])
def test_eval_writes_one_json_line_per_input(arith, defuzz):
    lines = '{"E": 0.5, "EC": -1.2}\n\n{"E": -3, "EC": 3}\n'
    result = run_alex(["fuzzy", "eval", "--builtin", "seed-fuzzy-pid", "--arith", arith,
                       "--defuzz", defuzz], stdin=lines)
    assert result.returncode == 0, result.stderr
    out = [json.loads(line) for line in result.stdout.splitlines()]
    assert len(out) == 2 and set(out[0]) == {"dKp", "dKi", "dKd"}
    expected = SEED.evaluate([0.5, -1.2], defuzz)
    tolerance = 1e-12 if arith == "float" else 0.02
    assert out[0]["dKp"] == pytest.approx(expected[0], abs=tolerance)
    assert out[0]["dKd"] == pytest.approx(expected[2], abs=tolerance)


def test_eval_points_option_changes_the_discrete_centroid():
    line = '{"E": 0.37, "EC": -1.61}\n'
    a = run_alex(["fuzzy", "eval", "--defuzz", "discrete", "--points", "11"], stdin=line)
    b = run_alex(["fuzzy", "eval", "--defuzz", "discrete", "--points", "1001"], stdin=line)
    assert json.loads(a.stdout)["dKp"] == pytest.approx(SEED.evaluate([0.37, -1.61], "discrete", 11)[0])
    assert json.loads(a.stdout) != json.loads(b.stdout)


@pytest.mark.parametrize("bad, fragment", [
    ("not json", "line 2: not JSON"),
    ('{"E": 1}', "line 2: missing input 'EC'"),
    ('{"E": "x", "EC": 0}', "line 2: input 'E' must be a finite number"),
    ('{"E": Infinity, "EC": 0}', "line 2: input 'E' must be a finite number"),
    ('{"E": 0, "EC": NaN}', "line 2: input 'EC' must be a finite number"),
    ('[1, 2]', "line 2: expected a JSON object"),
    ('{"E": 0, "EC": 0, "X": 1}', "line 2: unknown input(s) X"),
])
def test_a_malformed_line_names_its_number_and_exits_2(bad, fragment):
    result = run_alex(["fuzzy", "eval"], stdin='{"E": 0, "EC": 0}\n' + bad + "\n")
    assert result.returncode == 2
    assert fragment in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stdout.splitlines()) == 1     # the good line before it was answered


def test_export_loads_back_into_the_same_controller(tmp_path):
    exported = run_alex(["fuzzy", "export", "--builtin", "seed-fuzzy-pid", "--format", "fis"])
    assert exported.returncode == 0
    path = tmp_path / "seed.fis"
    path.write_text(exported.stdout)
    lines = "".join(json.dumps({"E": e / 3, "EC": -e / 5}) + "\n" for e in range(-9, 10))
    from_builtin = run_alex(["fuzzy", "eval"], stdin=lines)
    from_file = run_alex(["fuzzy", "eval", "--fis", str(path)], stdin=lines)
    assert from_file.returncode == 0, from_file.stderr
    assert from_file.stdout == from_builtin.stdout


def test_a_broken_fis_file_is_one_clear_line(tmp_path):
    path = tmp_path / "broken.fis"
    path.write_text("[System]\nType='mamdani'\n[Input1]\nName='x'\nRange=[0 1]\n"
                    "MF1='a':'bellmf',[1 2 3]\n")
    result = run_alex(["fuzzy", "eval", "--fis", str(path)], stdin="")
    assert result.returncode == 2
    assert f"{path}:6: unknown membership function type 'bellmf'" in result.stderr
    missing = run_alex(["fuzzy", "eval", "--fis", str(tmp_path / "nope.fis")], stdin="")
    assert missing.returncode == 2 and "cannot read" in missing.stderr


def test_surface_prints_three_tables_and_writes_pngs(tmp_path):
    require_module("matplotlib")
    result = run_alex(["fuzzy", "surface", "--out", str(tmp_path), "--steps", "7"])
    assert result.returncode == 0, result.stderr
    for name in ("dKp", "dKi", "dKd"):
        assert f"{name}(E, EC)" in result.stdout
        png = tmp_path / f"seed-fuzzy-pid-{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the 7-step table is the rule table itself: row NB, column NB of Tab 3.1 is PB
    first_row = result.stdout.splitlines()[2].split()
    assert float(first_row[0]) == -3.0 and float(first_row[1]) == pytest.approx(2.67, abs=0.01)
