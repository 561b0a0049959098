"""`alex color ...` through the real CLI (python -m host), with the sim
back-end where a sensor is needed."""
import json

from conftest import run_alex
from shared.color.table41 import TAB41_PERIODS_US, tab41_readings


def lines_of(table):
    return "".join(json.dumps({"r": p[0], "g": p[1], "b": p[2]}) + "\n" for _, _, p in table)


def test_classify_tab41_json_lines():
    result = run_alex(["color", "classify"], stdin=lines_of(tab41_readings()))
    assert result.returncode == 0, result.stderr
    out = [json.loads(line) for line in result.stdout.splitlines()]
    assert [o["color"] for o in out] == [c for c, _, _ in tab41_readings()]
    assert set(out[0]) == {"color", "confidence", "memberships"}
    assert 0 <= out[0]["confidence"] <= 1 and len(out[0]["memberships"]) == 7


def test_classify_hz_and_the_seed_classifiers():
    hz = {k: 1e6 / v for k, v in zip("rgb", TAB41_PERIODS_US["red"][0])}
    result = run_alex(["color", "classify", "--units", "hz"], stdin=json.dumps(hz) + "\n")
    assert json.loads(result.stdout)["color"] == "red"
    green_near = json.dumps(dict(zip("rgb", TAB41_PERIODS_US["green"][1]))) + "\n"
    seed = run_alex(["color", "classify", "--classifier", "seed"], stdin=green_near)
    assert seed.returncode == 0 and json.loads(seed.stdout)["color"] == "blue"   # the seed's miss
    rules = run_alex(["color", "classify", "--classifier", "seed-rules"], stdin=green_near)
    assert rules.returncode == 0 and "memberships" in json.loads(rules.stdout)


def test_bad_line_names_its_number_and_exits_2_without_traceback():
    stdin = '{"r": 252, "g": 399, "b": 258}\n\n{"r": 252, "g": -1, "b": 258}\n{"r": 1, "g": 1, "b": 1}\n'
    result = run_alex(["color", "classify"], stdin=stdin)
    assert result.returncode == 2
    assert len(result.stdout.splitlines()) == 1                 # the good line was answered
    assert "line 3" in result.stderr and '"g"' in result.stderr
    assert "Traceback" not in result.stderr
    for bad, clue in (("not json\n", "not JSON"), ("[1, 2, 3]\n", "JSON object"),
                      ('{"r": 1, "g": 2}\n', '"b"'), ('{"r": true, "g": 2, "b": 3}\n', '"r"')):
        result = run_alex(["color", "classify"], stdin=bad)
        assert result.returncode == 2 and "line 1" in result.stderr and clue in result.stderr
        assert "Traceback" not in result.stderr


def readings_line(*periods):
    return json.dumps({"readings": [dict(zip("rgb", p)) for p in periods]}) + "\n"


def test_classify_fuses_the_readings_of_a_line():
    red_far = TAB41_PERIODS_US["red"][0]
    nearby = tuple(p * 1.01 for p in red_far)
    stdin = readings_line(red_far, nearby) + json.dumps(dict(zip("rgb", red_far))) + "\n"
    result = run_alex(["color", "classify"], stdin=stdin)
    assert result.returncode == 0, result.stderr
    fused, single = [json.loads(line) for line in result.stdout.splitlines()]
    assert fused["color"] == single["color"] == "red"
    assert set(fused) == {"color", "confidence", "memberships"}
    # the seed's classifiers take readings too (their geometric mean)
    seed = run_alex(["color", "classify", "--classifier", "seed"], stdin=readings_line(red_far, red_far))
    assert seed.returncode == 0 and json.loads(seed.stdout)["color"] == "red"


def test_bad_readings_are_named_and_exit_2_without_traceback():
    good = readings_line(TAB41_PERIODS_US["red"][0])
    cases = (('{"readings": []}\n', "non-empty list"),
             ('{"readings": {"r": 1}}\n', "non-empty list"),
             ('{"readings": [{"r": 1, "g": 2, "b": 3}, 7]}\n', "reading 2"),
             ('{"readings": [{"r": 1, "g": 2, "b": 3}, {"r": 1, "g": 2}]}\n', 'reading 2: no "b"'),
             ('{"readings": [{"r": 1, "g": 0, "b": 3}]}\n', 'reading 1: "g" must be a positive'),
             ('{"readings": [{"r": 1, "g": 2, "b": 3}], "r": 5}\n', "not both"),
             (json.dumps({"readings": [{"r": 1, "g": 2, "b": 3}] * 65}) + "\n", "at most 64"))
    for bad, clue in cases:
        result = run_alex(["color", "classify"], stdin=good + bad)
        assert result.returncode == 2, (bad, result.stderr)
        assert "line 2" in result.stderr and clue in result.stderr, (clue, result.stderr)
        assert "Traceback" not in result.stderr and len(result.stdout.splitlines()) == 1


def test_read_samples_is_the_number_of_fused_readings():
    one = run_alex(["color", "read", "--hal", "sim", "--samples", "1", "--sim-color", "green"])
    three = run_alex(["color", "read", "--hal", "sim", "--samples", "3", "--sim-color", "green",
                      "--sim-noise", "0.03", "--sim-stray", "0.02", "--sim-law", "exponential"])
    assert one.returncode == 0 and three.returncode == 0, one.stderr + three.stderr
    a, b = json.loads(one.stdout), json.loads(three.stdout)
    assert a["readings"] == 1 and b["readings"] == 3 and b["color"] == "green"
    # reading_us is one full R, G, B and clear reading: the 30 ms budget's
    assert a["reading_us"] <= 30000 and b["reading_us"] <= 30000
    assert b["result_us"] >= 3 * 0.5 * b["reading_us"] and a["result_us"] == a["reading_us"]
    for bad in ("0", "51"):
        result = run_alex(["color", "read", "--hal", "sim", "--samples", bad])
        assert result.returncode == 2 and "--samples must be 1..50" in result.stderr
        assert "Traceback" not in result.stderr


def test_calibrate_learn_read_on_the_sim_back_end(tmp_path):
    path = str(tmp_path / "cal.toml")
    calibrate = run_alex(["color", "calibrate", "--hal", "sim", "--output", path, "--samples", "3"],
                         stdin="\n\n")
    assert calibrate.returncode == 0, calibrate.stderr
    assert "Dark" in calibrate.stdout and "White" in calibrate.stdout and path in calibrate.stdout
    text = open(path).read()
    assert "[dark]" in text and "[white]" in text and 'date = "' in text

    learn = run_alex(["color", "learn", "orange", "--hal", "sim", "--calibration", path,
                      "--distances", "2,8", "--samples", "3"], stdin="\n\n")
    assert learn.returncode == 0, learn.stderr
    assert "[colors.orange]" in open(path).read()

    read = run_alex(["color", "read", "--hal", "sim", "--calibration", path, "--count", "2",
                     "--sim-color", "orange", "--sim-distance-cm", "5"])
    assert read.returncode == 0, read.stderr
    results = [json.loads(line) for line in read.stdout.splitlines()]
    assert [r["color"] for r in results] == ["orange", "orange"]
    # the default result fuses 2 readings, each within the 30 ms budget
    assert results[0]["readings"] == 2 and results[0]["reading_us"] <= 30000
    assert len(results[0]["normalised"]) == 4

    classify = run_alex(["color", "classify", "--calibration", path],
                        stdin=json.dumps(dict(zip("rgb", TAB41_PERIODS_US["red"][1]))) + "\n")
    assert json.loads(classify.stdout)["color"] == "red"


def test_calibrate_stops_cleanly_when_input_ends(tmp_path):
    path = tmp_path / "cal.toml"
    result = run_alex(["color", "calibrate", "--hal", "sim", "--output", str(path)], stdin="\n")
    assert result.returncode == 2 and "white step" in result.stderr
    assert not path.exists() and "Traceback" not in result.stderr
    quit_early = run_alex(["color", "calibrate", "--hal", "sim", "--output", str(path)], stdin="q\n")
    assert quit_early.returncode == 2 and "nothing was written" in quit_early.stderr


def test_missing_and_corrupt_calibration_files_are_named(tmp_path):
    missing = str(tmp_path / "missing.toml")
    result = run_alex(["color", "classify", "--calibration", missing], stdin="")
    assert result.returncode == 2 and missing in result.stderr and "Traceback" not in result.stderr
    corrupt = tmp_path / "corrupt.toml"
    corrupt.write_text("[dark\n")
    result = run_alex(["color", "learn", "red", "--hal", "sim", "--calibration", str(corrupt)], stdin="")
    assert result.returncode == 2 and str(corrupt) in result.stderr and "corrupt" in result.stderr


def test_read_without_a_sensor_package_says_which_is_missing():
    import importlib.util
    import pytest
    if importlib.util.find_spec("lgpio") is not None:
        pytest.skip("lgpio is installed here: this is a Pi")
    result = run_alex(["color", "read", "--hal", "lgpio"])
    assert result.returncode == 2 and "'lgpio'" in result.stderr and "python3-lgpio" in result.stderr
    assert "Traceback" not in result.stderr


def test_learn_rejects_bad_names(tmp_path):
    result = run_alex(["color", "learn", "unknown", "--hal", "sim"])
    assert result.returncode == 2 and "not 'unknown'" in result.stderr


def test_a_huge_integer_is_a_bad_line_not_an_overflow():
    huge = "1" + "0" * 400
    stdin = '{"r": 252, "g": 399, "b": 258}\n{"r": %s, "g": 399, "b": 258}\n' % huge
    result = run_alex(["color", "classify"], stdin=stdin)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "line 2" in result.stderr and '"r"' in result.stderr and "finite" in result.stderr
    assert len(result.stderr) < 400                    # the number is not echoed whole
    assert len(result.stdout.splitlines()) == 1


def test_unknown_sim_colours_are_refused_before_the_sensor_opens(tmp_path):
    learn = run_alex(["color", "learn", "Rouge", "--hal", "sim", "--calibration",
                      str(tmp_path / "none.toml")], stdin="\n\n\n")
    read = run_alex(["color", "read", "--hal", "sim", "--sim-color", "nope"])
    calibrate = run_alex(["color", "calibrate", "--hal", "sim", "--sim-color", "nope",
                          "--output", str(tmp_path / "c.toml")], stdin="\n\n")
    for result, clue in ((read, "'nope'"), (calibrate, "'nope'")):
        assert result.returncode == 2 and clue in result.stderr and "red" in result.stderr
        assert "Traceback" not in result.stderr
    assert learn.returncode == 2 and "Traceback" not in learn.stderr      # no file yet: named
    path = tmp_path / "cal.toml"
    assert run_alex(["color", "calibrate", "--hal", "sim", "--output", str(path)],
                    stdin="\n\n").returncode == 0
    learn = run_alex(["color", "learn", "Rouge", "--hal", "sim", "--calibration", str(path)],
                     stdin="\n\n\n")
    assert learn.returncode == 2 and "'rouge'" in learn.stderr and "Traceback" not in learn.stderr


def test_unwritable_output_is_named_and_leaves_nothing(tmp_path):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    directory = tmp_path / "adir"
    directory.mkdir()
    for output in (blocker / "cal.toml", directory):
        result = run_alex(["color", "calibrate", "--hal", "sim", "--output", str(output)],
                          stdin="\n\n")
        assert result.returncode == 2 and str(output) in result.stderr
        assert "Traceback" not in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir", "afile"]
    assert not list(directory.iterdir())


def test_recalibrating_keeps_learnt_colours_and_a_backup(tmp_path):
    path = tmp_path / "cal.toml"
    calibrate = ["color", "calibrate", "--hal", "sim", "--output", str(path), "--samples", "3"]
    assert run_alex(calibrate, stdin="\n\n").returncode == 0
    learn = run_alex(["color", "learn", "orange", "--hal", "sim", "--calibration", str(path),
                      "--distances", "2,8", "--samples", "3"], stdin="\n\n")
    assert learn.returncode == 0, learn.stderr
    before = path.read_text()
    # a brighter lamp: new references, and orange must still be recognised
    again = run_alex(calibrate + ["--sim-gain", "1.3"], stdin="\n\n")
    assert again.returncode == 0, again.stderr
    assert "Kept the old file's 1 learnt colour(s) (orange)" in again.stdout
    assert (tmp_path / "cal.toml.bak").read_text() == before
    assert "[colors.orange]" in path.read_text() and path.read_text() != before
    read = run_alex(["color", "read", "--hal", "sim", "--calibration", str(path),
                     "--sim-color", "orange", "--sim-distance-cm", "5", "--sim-gain", "1.3"])
    assert read.returncode == 0 and json.loads(read.stdout)["color"] == "orange", read.stdout


def test_learn_says_which_distance_law_the_cards_follow(tmp_path):
    path = str(tmp_path / "cal.toml")
    assert run_alex(["color", "calibrate", "--hal", "sim", "--output", path, "--samples", "3"],
                    stdin="\n\n").returncode == 0
    two = run_alex(["color", "learn", "blue", "--hal", "sim", "--calibration", path,
                    "--distances", "2,8", "--samples", "3", "--sim-law", "exponential"], stdin="\n\n")
    assert two.returncode == 0 and "not told yet" in two.stdout
    three = run_alex(["color", "learn", "red", "--hal", "sim", "--calibration", path,
                      "--samples", "3", "--sim-law", "exponential"], stdin="\n\n\n")
    assert three.returncode == 0, three.stderr
    line = [l for l in three.stdout.splitlines() if l.startswith("Distance law")][0]
    assert line.split(": ")[1].startswith("exponential")
