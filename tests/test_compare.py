"""`alex compare`: the matrix over seeded courses (host/apps/compare.py)."""
import json

import pytest

from shared.pid_uno import GAIN_FRACTION_BITS

from host.apps import compare
from shared.drive import config

TUNED = ((20.0, 0.05, 2.0), (20.0, 0.05, 2.0))   # any base gains: the shape is under test


def _tiny_configs():
    configs = compare.matrix_configurations(TUNED)
    keep = [("single", "pid", "seed"), ("per_wheel", "fuzzy_pid_mirrored", "tuned")]
    return [c for c in configs if (c.structure, c.controller, c.gain_set) in keep]


def test_matrix_has_the_issue_json_shape_and_is_deterministic():
    a = compare.run_matrix(2, seed=5, configurations=_tiny_configs(), progress=False)
    b = compare.run_matrix(2, seed=5, configurations=_tiny_configs(), progress=False,
                           jobs=2)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert a["courses"] == 2 and a["seed"] == 5
    assert len(a["runs"]) == 2
    for entry in a["runs"] + [a["default"]]:
        for key in ("structure", "controller", "gains", "disconnects"):
            assert key in entry
        assert entry["runs"] == 2 and 0 <= entry["disconnects"] <= 2
        for metric in compare.METRICS:
            assert set(entry[metric]) == {"mean", "worst"}
        assert set(entry["per_course"]) == {"flat", "up"}
        for per in entry["per_course"].values():
            assert "disconnects" in per and "final_error_mm" in per
    d = a["default"]
    assert (d["structure"], d["gains"]) == (config.STRUCTURE_NAMES[
        config.DriveSettings().loop_structure], "default")


def test_another_seed_gives_other_courses():
    a = compare.course_plan(10, 1)
    b = compare.course_plan(10, 2)
    assert [k for _, k, _ in a] == [k for _, k, _ in b] == list(compare.COURSE_KINDS) * 2
    assert {s for _, _, s in a}.isdisjoint({s for _, _, s in b})


def test_pid_stiff_sits_at_the_top_of_the_fuzzy_range():
    base = compare.seed_base()
    stiff = compare.build_gains(base, "pid_stiff").to_wire()
    plain = compare.build_gains(base, "pid").to_wire()
    scales = [s / 65536.0 for s in plain[9:12]]
    for g in range(3):
        # base + 3 scales, each rounded to the gain's binary point (shared/pid_uno.py)
        resolution = 1.0 / (1 << GAIN_FRACTION_BITS[g])
        assert stiff[g] / 65536.0 == pytest.approx(base[0][g] + 3 * scales[g],
                                                   abs=4 * resolution)
    assert stiff[6] == 0


def test_compare_cli_writes_json(tmp_path, capsys):
    from host.cli import main
    out = tmp_path / "m.json"
    assert main(["compare", "--courses", "1", "--seed", "2", "--jobs", "1", "--quiet",
                 "--speed", "400", "--json", str(out)]) == 0
    stdout = capsys.readouterr().out
    data = json.loads(out.read_text())
    assert data["courses"] == 1 and len(data["runs"]) == 16 and "default" in data
    assert {(r["structure"], r["controller"], r["gains"]) for r in data["runs"]} == {
        (s, c, g) for s in compare.STRUCTURES for c in compare.CONTROLLERS
        for g in compare.GAIN_SETS}
    assert "| single | pid | seed |" in stdout


def test_lockstep_runner_matches_the_twin():
    from host.apps import tune
    from host.sim.courses import make_course
    runs = []
    for fast in (False, True):
        course = make_course("bumps", 4)
        twin = tune.make_twin(course, 4, config.DriveSettings(), config.DEFAULT_GAINS)
        twin.run_ms(20)
        twin.brain.robot.brain.start_move(600, 200)
        ticks = []
        if fast:
            compare.run_lockstep(twin, lambda tw: ticks.append(tw.plant.left_ticks),
                                 lambda: False, 3000)
        else:
            twin.on_tick = lambda tw: ticks.append(tw.plant.left_ticks)
            twin.run_ms(3000)
        p = twin.plant
        runs.append((ticks, p.left_ticks, p.right_ticks, p.x_mm, p.y_mm, p.heading_rad,
                     twin.now_ms))
    assert runs[0] == runs[1]


def test_shared_terrain_cache_gives_the_same_run(monkeypatch):
    conf = compare.default_configuration()
    compare._TERRAIN.clear()
    first = compare.run_course(conf, "maze", 8, speed_mm_s=400)
    second = compare.run_course(conf, "maze", 8, speed_mm_s=400)   # from the shared cache
    assert ("maze", 8) in compare._TERRAIN
    monkeypatch.setattr(compare, "share_terrain", lambda plant, key: None)
    plain = compare.run_course(conf, "maze", 8, speed_mm_s=400)
    assert first == second == plain


def test_a_bump_under_one_wheel_disconnects_single_but_not_per_wheel():
    """The matrix's headline on one course: the seed's single loop cannot see
    the other wheel lag on a bump; per-wheel loops correct it."""
    configs = {(c.structure, c.controller, c.gain_set): c
               for c in compare.matrix_configurations(TUNED)}
    single = compare.run_course(configs[("single", "pid", "seed")], "bumps", 3)
    per_wheel = compare.run_course(configs[("per_wheel", "pid", "seed")], "bumps", 3)
    assert single["disconnected"] and single["final_error_mm"] > 1000
    assert not per_wheel["disconnected"] and per_wheel["final_error_ticks"] <= 5
