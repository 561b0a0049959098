"""The TCS3200 driver end to end on the sim back-end: the square wave comes
from the sensor model, through the same pins a Pi would drive."""
import pytest

from device.hal.sim import SimHal
from device.hal.sim_tcs3200 import SimScene, SimTCS3200
from device.hal.ticks import TICKS_PERIOD
from device.tcs3200 import (FILTER_PINS, SCALING_PINS, SensorRangeError, SensorTimeout, TCS3200,
                            median)
from shared.color.sensor_model import SensorModel
from shared.color.table41 import COLORS, TAB41_PERIODS_US

PINS = {"s0": 17, "s1": 27, "s2": 22, "s3": 23, "out": 24}
READING_LIMIT_US = 30000


def rig(scene, **hal_options):
    hal = SimHal(**hal_options)
    sim = SimTCS3200(hal, scene=scene, **PINS)
    return hal, sim, TCS3200(hal, **PINS)


def test_datasheet_pin_tables():
    assert SCALING_PINS == {0: (0, 0), 2: (0, 1), 20: (1, 0), 100: (1, 1)}
    assert FILTER_PINS == {"r": (0, 0), "b": (0, 1), "clear": (1, 0), "g": (1, 1)}


@pytest.mark.parametrize("color", COLORS)
@pytest.mark.parametrize("column, distance_cm", [(0, 8.0), (1, 2.0)])
def test_reads_tab41_periods_within_half_a_percent(color, column, distance_cm):
    hal, sim, sensor = rig(SimScene(color, distance_cm), edge_jitter_us=2.0, seed=3)
    reading = sensor.read()
    expected = TAB41_PERIODS_US[color][column]
    for channel, expected_us in zip(reading[:3], expected):
        assert channel.period_us == pytest.approx(expected_us, rel=0.005)
        assert channel.frequency_hz == pytest.approx(1e6 / channel.period_us)
    assert reading.time_us <= READING_LIMIT_US


def test_full_reading_within_30_ms_on_the_darkest_card_with_jitter_and_overheads():
    # black at 8 cm is the longest period of Tab 4.1; overheads as on a Pi (see docs/benchmarks.md)
    hal, sim, sensor = rig(SimScene("black", 8.0, noise=0.03), edge_jitter_us=5.0,
                           pin_write_us=5.0, call_overhead_us=100.0)
    times = [sensor.read().time_us for _ in range(10)]
    assert max(times) <= READING_LIMIT_US


def test_adaptive_n_times_more_periods_of_a_brighter_card():
    hal, sim, sensor = rig(SimScene("black", 8.0))
    dark = sensor.read_channel("r").periods
    sim.scene.color, sim.scene.distance_cm = "white", 2.0
    sim.refresh()
    bright = sensor.read_channel("r").periods
    assert 4 <= dark < bright <= 64


def test_no_signal_times_out_in_bounded_time():
    hal, sim, sensor = rig(SimScene("red", 4.0, fault="no_signal"))
    start_us = hal.now_us
    with pytest.raises(SensorTimeout) as info:
        sensor.read()
    waited_us = hal.now_us - start_us
    assert 0 < waited_us <= 50000
    assert "stays LOW" in str(info.value) and "GPIO24" in str(info.value)


def test_stuck_high_pin_is_named():
    hal, sim, sensor = rig(SimScene("red", 4.0, fault="stuck_high"))
    with pytest.raises(SensorTimeout) as info:
        sensor.read()
    assert "stuck HIGH" in str(info.value)


def test_power_down_is_reported_not_waited_for():
    hal, sim, sensor = rig(SimScene("red", 4.0))
    sensor.power_down()
    start_us = hal.now_us
    with pytest.raises(SensorTimeout) as info:
        sensor.read_channel("g")
    assert "powered down" in str(info.value)
    assert hal.now_us - start_us < 1000


def test_frequency_above_full_scale_is_a_range_error():
    hal, sim, sensor = rig(SimScene("red", 4.0, forced_frequency_hz=400000.0))
    with pytest.raises(SensorRangeError) as info:
        sensor.read_channel("r")
    assert "full scale" in str(info.value)
    sensor.set_scaling(100)          # 400 kHz is fine at 100 % (600 kHz full scale)
    assert sensor.read_channel("r").frequency_hz == pytest.approx(400000, rel=0.01)


def test_lost_edges_are_rejected_by_the_median():
    hal, sim, sensor = rig(SimScene("orange", 5.0), edge_drop_probability=0.1, seed=9)
    expected_us = 1e6 / SensorModel().reflected_hz("orange", 5.0)[1]
    reading = sensor.read_channel("g")
    assert reading.rejected > 0
    assert reading.period_us == pytest.approx(expected_us, rel=0.005)


def test_readings_straddling_the_tick_wrap():
    hal, sim, sensor = rig(SimScene("blue", 3.0), start_us=TICKS_PERIOD - 3000)
    reading = sensor.read()
    expected = SensorModel().reflected_hz("blue", 3.0)
    for channel, hz in zip(reading[:3], expected):
        assert channel.frequency_hz == pytest.approx(hz, rel=0.005)


def test_scaling_follows_s0_s1():
    hal, sim, sensor = rig(SimScene("purple", 4.0))
    at_20 = sensor.read_channel("b").frequency_hz
    sensor.set_scaling(2)
    at_2 = sensor.read_channel("b").frequency_hz
    assert at_2 == pytest.approx(at_20 / 10, rel=0.01)
    with pytest.raises(ValueError):
        sensor.set_scaling(50)


def test_median():
    assert median([5, 1, 3]) == 3
    assert median([4, 1, 3, 2]) == 2.5
