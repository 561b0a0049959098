"""The brain's integer geometry (shared/drive/geometry.py) against the float
kinematics (shared/kinematics.py), its bounds over SET_PARAMS's range, and
its refusals. The firmware's port is checked against it bit for bit in
tests/test_firmware_drive.py."""
import itertools
import math

import pytest
from hypothesis import assume, given, settings, strategies as st

from shared.drive import geometry
from shared.drive.geometry import INT_INPUT_LIMIT, DriveFactors, ratio_factor, round_ratio
from shared.errors import ConfigError
from shared.kinematics import DriveGeometry
from shared.protocol import messages as m

PROPERTY = settings(deadline=None, max_examples=200)
PI_ERROR = abs(geometry.PI_NUMERATOR / geometry.PI_DENOMINATOR - math.pi) / math.pi


def wire_range(name):
    spec = m.BY_NAME["SET_PARAMS"]
    for field in spec.fields:
        if field[0] == name:
            return field[2], field[3]
    raise KeyError(name)


@st.composite
def usual_factors(draw):
    """The usual robots' geometries (those the integer path holds)."""
    while True:
        try:
            return DriveFactors(draw(st.integers(30000, 120000)), draw(st.integers(80000, 300000)),
                                draw(st.sampled_from([12, 20, 48, 192, 360, 1440, 4096])),
                                draw(st.integers(0, 5000)), draw(st.integers(0, 5000)))
        except ConfigError:
            continue


def factor_value(factor):
    mantissa, shift = factor
    return mantissa / 2 ** shift


def within(factor, exact):
    """A factor within half its last step plus pi's approximation of exact."""
    mantissa, shift = factor
    return abs(factor_value(factor) - exact) <= 0.5 / 2 ** shift + 2 * PI_ERROR * exact + 1e-12


@PROPERTY
@given(st.integers(10000, 500000), st.integers(20000, 1000000), st.integers(1, 20000))
def test_each_factor_is_the_float_geometry_to_its_last_bit(d_um, track_um, ticks_per_rev):
    try:
        factors = DriveFactors(d_um, track_um, ticks_per_rev, 600, 720)
    except ConfigError:
        assume(False)  # a refusal; too many and hypothesis fails the test
    floats = DriveGeometry(d_um / 1000.0, track_um / 1000.0, ticks_per_rev)
    period_s = 0.01
    assert within(factors.ticks_per_mm, 1.0 / floats.mm_per_tick)
    assert within(factors.ticks_per_deg, floats.ticks_per_deg)
    assert within(factors.move_speed, 1024 * period_s / floats.mm_per_tick)
    assert within(factors.turn_speed, 1024 * period_s * floats.ticks_per_deg)
    assert within(factors.um_per_tick, 1000.0 * floats.mm_per_tick)
    assert within(factors.mdeg_per_diff, 1000.0 * floats.mm_per_tick / track_um * 180000 / math.pi)
    move_accel = 600 * 1024 * period_s ** 2 / floats.mm_per_tick
    assert abs(factors.move_accel_q10 - max(1, move_accel)) <= 0.5 + 2 * PI_ERROR * move_accel


@PROPERTY
@given(usual_factors(), st.integers(-INT_INPUT_LIMIT, INT_INPUT_LIMIT))
def test_conversions_round_symmetrically_within_half_a_tick(factors, value):
    ticks = factors.mm_to_ticks(value)
    exact = value * factor_value(factors.ticks_per_mm)
    assert abs(ticks - exact) <= 0.5 and factors.mm_to_ticks(-value) == -ticks
    turn = factors.turn_deg_to_ticks(value)
    assert abs(turn - value * factor_value(factors.ticks_per_deg)) <= 0.5
    assert factors.turn_deg_to_ticks(-value) == -turn


@PROPERTY
@given(st.integers(1, (1 << 62) - 1), st.integers(1, (1 << 62) - 1))
def test_ratio_factor_takes_the_largest_shift_that_fits(numerator, denominator):
    try:
        mantissa, shift = ratio_factor(numerator, denominator, "x")
    except ConfigError:
        assert round_ratio(numerator, denominator) >= 1 << 15
        return
    assert mantissa == round_ratio(numerator << shift, denominator) < 1 << 15
    assert shift == 15 or round_ratio(numerator << (shift + 1), denominator) >= 1 << 15


def test_every_numerator_and_denominator_fits_the_firmwares_8_bytes():
    """Over SET_PARAMS's corners and DriveSettings' int16 accelerations."""
    corners = [wire_range(name) for name in ("wheel_diameter_um", "track_um", "ticks_per_rev")]
    corners.append((0, 32767))
    corners.append((0, 32767))
    for parameters in itertools.product(*corners):
        for _, _, (numerator, denominator), numerator_mask, denominator_mask \
                in geometry.RATIOS:
            assert geometry._product(numerator, numerator_mask, parameters) < 1 << 62
            assert 0 < geometry._product(denominator, denominator_mask, parameters) < 1 << 62


def test_a_geometry_the_integer_path_cannot_hold_is_refused_by_name():
    with pytest.raises(ConfigError, match="um per tick"):
        DriveFactors(10000, 140000, 20000, 600, 720)      # 1.6 um a tick
    with pytest.raises(ConfigError, match="ticks per mm.*too small"):
        DriveFactors(500000, 140000, 1, 600, 720)
    with pytest.raises(ConfigError, match="ticks_per_rev must be > 0"):
        DriveFactors(65000, 140000, 0, 600, 720)
    with pytest.raises(ConfigError, match="distance_mm"):
        DriveFactors(65000, 140000, 192, 600, 720).mm_to_ticks(INT_INPUT_LIMIT + 1)
