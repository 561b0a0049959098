"""The sensor model: through both columns of Tab 4.1, physically shaped in
between, and reproducible on CPython and MicroPython."""
import pytest

from conftest import run_micropython
from shared.color.rng import Rng
from shared.color.laws import LAW_NAMES, fit_law, interpolate, law_level
from shared.color.sensor_model import SensorModel, fit_inverse_square
from shared.color.table41 import COLORS, TAB41_PERIODS_US


@pytest.mark.parametrize("law", LAW_NAMES)
@pytest.mark.parametrize("color", COLORS)
def test_every_law_passes_through_both_columns_and_falls_off(color, law):
    model = SensorModel(law=law)
    far_us, near_us = TAB41_PERIODS_US[color]
    for distance_cm, periods in ((8.0, far_us), (2.0, near_us)):
        for hz, period_us in zip(model.reflected_hz(color, distance_cm), periods):
            assert 1e6 / hz == pytest.approx(period_us, rel=1e-9)
    series = [model.reflected_hz(color, 1.0 + 0.5 * i) for i in range(40)]
    for channel in range(3):
        values = [s[channel] for s in series]
        assert all(a > b > 0 for a, b in zip(values, values[1:]))


def test_the_laws_differ_between_the_columns():
    at_5cm = [1e6 / SensorModel(law=law).reflected_hz("red", 5.0)[0] for law in LAW_NAMES]
    assert len(set(round(p) for p in at_5cm)) == len(LAW_NAMES)
    assert max(at_5cm) - min(at_5cm) > 40          # µs: the family is wide


@pytest.mark.parametrize("law", LAW_NAMES)
def test_a_law_fits_and_interpolates_through_its_points(law):
    alpha, beta = fit_law(law, 2.0, 4000.0, 8.0, 1500.0)
    assert law_level(law, alpha, beta, 2.0) == pytest.approx(4000.0)
    assert law_level(law, alpha, beta, 8.0) == pytest.approx(1500.0)
    assert interpolate(law, 2.0, 4000.0, 8.0, 1500.0, 5.0) == pytest.approx(law_level(law, alpha, beta, 5.0))
    with pytest.raises(ValueError):
        fit_law(law, 3.0, 1.0, 3.0, 2.0)
    with pytest.raises(ValueError):
        SensorModel(law="cubic")


def test_stray_light_is_a_fraction_of_the_white_card_on_every_channel():
    model = SensorModel()
    base = model.channels_hz("black", 8.0, gain=0.7)
    lit = model.channels_hz("black", 8.0, gain=0.7, stray=0.05)
    white = [1e6 / p for p in TAB41_PERIODS_US["white"][1]]
    for i in range(3):
        assert lit[i] - base[i] == pytest.approx(0.05 * white[i], rel=1e-6)
    assert lit[3] - base[3] == pytest.approx(0.05 * sum(white), rel=1e-6)


def test_the_sim_scene_takes_a_law_and_stray_light():
    from device.hal.sim import SimHal
    from device.hal.sim_tcs3200 import SimScene, SimTCS3200
    from device.tcs3200 import TCS3200
    pins = {"s0": 17, "s1": 27, "s2": 22, "s3": 23, "out": 24}
    hal = SimHal(seed=2)
    SimTCS3200(hal, scene=SimScene("red", 5.0, law="square-stray", stray=0.03), **pins)
    reading = TCS3200(hal, **pins).read()
    expected = SensorModel(law="square-stray").channels_hz("red", 5.0, stray=0.03)
    assert reading.r.frequency_hz == pytest.approx(expected[0], rel=0.01)
    assert reading.g.frequency_hz == pytest.approx(expected[1], rel=0.01)


@pytest.mark.parametrize("color", COLORS)
def test_passes_through_both_columns(color):
    model = SensorModel()
    far_us, near_us = TAB41_PERIODS_US[color]
    for distance_cm, periods in ((8.0, far_us), (2.0, near_us)):
        for hz, period_us in zip(model.reflected_hz(color, distance_cm), periods):
            assert 1e6 / hz == pytest.approx(period_us, rel=1e-9)


@pytest.mark.parametrize("color", COLORS)
def test_dims_monotonically_and_is_not_linear_in_period(color):
    model = SensorModel()
    series = [model.reflected_hz(color, 2 + 0.25 * i) for i in range(25)]
    for channel in range(3):
        values = [s[channel] for s in series]
        assert all(a > b for a, b in zip(values, values[1:]))
        far_us, near_us = TAB41_PERIODS_US[color][0][channel], TAB41_PERIODS_US[color][1][channel]
        at_5cm_us = 1e6 / model.reflected_hz(color, 5.0)[channel]
        assert near_us < at_5cm_us < far_us
        assert at_5cm_us < (near_us + far_us) / 2     # irradiance, not period, is smooth


def test_inverse_square_fit():
    a, d0 = fit_inverse_square(1600.0, 100.0)          # 16x dimmer from 2 to 8 cm: plain 1/d^2
    assert d0 == pytest.approx(0.0, abs=1e-9) and a == pytest.approx(6400.0)
    a, d0 = fit_inverse_square(400.0, 100.0)           # 4x: (8 + d0) / (2 + d0) = 2
    assert d0 == pytest.approx(4.0) and a == pytest.approx(400.0 * 36)
    with pytest.raises(ValueError):
        fit_inverse_square(100.0, 200.0)


def test_gain_ambient_scaling_and_clear():
    model = SensorModel()
    base = model.channels_hz("red", 4.0)
    assert base[3] == pytest.approx(sum(base[:3]), rel=1e-3)
    brighter = model.channels_hz("red", 4.0, gain=1.3)
    assert brighter[0] == pytest.approx(1.3 * base[0], rel=1e-3)
    lit = model.channels_hz("red", 4.0, ambient_hz=500.0)
    assert lit[1] == pytest.approx(base[1] + 500.0, rel=1e-6)
    assert model.channels_hz("red", 4.0, scaling_percent=100)[2] == pytest.approx(5 * base[2], rel=1e-3)
    covered = model.channels_hz(None, 4.0, ambient_hz=0.0)
    assert max(covered) < 1.0                           # only the dark current


def test_noise_has_the_asked_for_spread():
    model, rng = SensorModel(), Rng(4)
    base = model.channels_hz("blue", 5.0)[0]
    values = [model.channels_hz("blue", 5.0, noise=0.03, rng=rng)[0] / base - 1 for _ in range(4000)]
    mean = sum(values) / len(values)
    spread = (sum((v - mean) ** 2 for v in values) / len(values)) ** 0.5
    assert abs(mean) < 0.002 and spread == pytest.approx(0.03, rel=0.05)


def test_rng_and_model_are_bit_identical_on_micropython(micropython):
    script = ("from shared.color.rng import Rng\n"
              "from shared.color.sensor_model import SensorModel\n"
              "r = Rng(42)\n"
              "print([r.next_u32() for _ in range(3)])\n"
              "m = SensorModel()\n"
              "print(repr(m.channels_hz('green', 3.5, 1.1, 0.0, 20, 0.03, Rng(7))[1]))\n")
    result = run_micropython(micropython, script)
    assert result.returncode == 0, result.stderr
    rng = Rng(42)
    lines = result.stdout.strip().split("\n")
    assert lines[0] == repr([rng.next_u32() for _ in range(3)])
    expected = SensorModel().channels_hz("green", 3.5, 1.1, 0.0, 20, 0.03, Rng(7))[1]
    assert float(lines[1]) == pytest.approx(expected, rel=1e-12)
