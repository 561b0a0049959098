"""docs/twin.md says what the plant does: its parameter table matches the
defaults file key for key, and its table of speeds matches host/sim/figures.py."""
import math
import re

import pytest

from host.sim import figures
from host.sim.courses import COURSE_NAMES
from host.sim.params import load_params, params_to_dict
from tests.conftest import REPO_ROOT

DOC = (REPO_ROOT / "docs" / "twin.md").read_text()
PARAMS = load_params()


def section(title):
    start = DOC.index(f"\n## {title}\n")
    end = DOC.find("\n## ", start + 1)
    return DOC[start:end if end >= 0 else len(DOC)]


def test_the_sections_the_lead_builds_on_are_there():
    for title in ("The plant", "Parameters", "Courses"):
        assert f"\n## {title}\n" in DOC


def test_the_parameter_table_lists_every_key_with_its_default():
    rows = dict(re.findall(r"^\| `(\w+)` \| ([^|]+) \|", section("Parameters"), re.M))
    defaults = {key: value for table in params_to_dict(PARAMS).values()
                for key, value in table.items()}
    assert set(rows) == set(defaults)
    for key, value in defaults.items():
        written = rows[key].strip().strip("`\"")
        if isinstance(value, bool):
            assert written == str(value).lower(), key
        elif isinstance(value, str):
            assert written == value, key
        else:
            assert float(written) == pytest.approx(value), key


def test_the_speed_table_is_what_the_figures_module_computes():
    rows = re.findall(r"^\| (flat|\d+° (?:up|down)) \| (\d+) \| ([-\d |]+)\|$",
                      section("The plant").replace("\u2212", "-"), re.M)   # a typeset minus
    assert len(rows) == 5
    for slope_text, start, speeds in rows:
        slope = 0.0 if slope_text == "flat" else float(slope_text.split("°")[0])
        slope = -slope if slope_text.endswith("down") else slope
        assert int(start) == figures.breakaway_pwm(PARAMS, slope)
        r_mm = PARAMS.body.wheel_diameter_mm / 2
        expected = [round(figures.terminal_speed_rad_s(PARAMS, pwm, slope) * r_mm)
                    for pwm in figures.TABLE_PWMS]
        assert [int(v) for v in speeds.split("|")] == expected


def test_every_built_in_course_is_described():
    courses = section("Courses")
    for name in COURSE_NAMES:
        assert f"| `{name}` |" in courses


def test_the_no_load_figure_is_the_documented_one():
    assert f"{figures.no_load_speed_rad_s(PARAMS) * 60 / (2 * math.pi):.0f} rpm ideal" in DOC
