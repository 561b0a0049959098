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


# Pi-like edge jitter (1 sigma per timestamp). The period is the span of the
# timed edges over their number, so jitter enters only at the two ends: with
# N periods of P µs the error is about sqrt(2) * 5 / (N * P), largest where N
# is capped (MAX_PERIODS) on the fastest signals. Measured by bench_color.py
# (docs/benchmarks.md, 100 readings per frequency): at most 0.51 % up to 10 kHz,
# 3.56 % at 20-120 kHz, mean error within 0.26 %. The bounds leave some room.
JITTER_US = 5.0
SWEEP_HZ = (1000, 2000, 5000, 10000, 20000, 30000, 40000, 60000, 73000, 100000, 120000)


@pytest.mark.parametrize("frequency_hz", SWEEP_HZ)
def test_period_is_unbiased_and_close_with_pi_like_jitter_from_1_to_120_khz(frequency_hz):
    hal, sim, sensor = rig(SimScene("white", 2.0, forced_frequency_hz=frequency_hz),
                           edge_jitter_us=JITTER_US, seed=3)
    errors = []
    for _ in range(40):
        sim.refresh()                    # a new phase each time
        sensor.select("g")               # then back to r: a fresh settle edge
        errors.append(sensor.read_channel("r").frequency_hz / frequency_hz - 1)
    bound = 0.04 if frequency_hz > 10000 else 0.008
    assert max(abs(e) for e in errors) < bound
    assert abs(sum(errors) / len(errors)) < 0.004        # no bias: the old estimate read +28 %


@pytest.mark.parametrize("frequency_hz", (1000, 5000, 10000))
def test_missed_edges_are_counted_not_averaged_in_with_jitter(frequency_hz):
    """Up to ~10 kHz at 5 µs jitter a lost edge is told from jitter and counted
    as the two periods it covers. (Above, where half a period is within 3
    spreads of jitter, every edge counts once: a lost one costs 1/N.)"""
    hal, sim, sensor = rig(SimScene("white", 2.0, forced_frequency_hz=frequency_hz),
                           edge_jitter_us=JITTER_US, edge_drop_probability=0.02, seed=4)
    rejected = 0
    for _ in range(20):
        sim.refresh()
        sensor.select("g")
        reading = sensor.read_channel("r")
        rejected += reading.rejected
        assert reading.frequency_hz == pytest.approx(frequency_hz, rel=0.008)
    assert rejected > 0


def test_period_from_periods_counts_missed_edges_and_drops_glitches():
    from device.tcs3200 import period_from_periods
    assert period_from_periods([100] * 10) == (100.0, 0)
    # a missed edge (200) is two periods; a glitch splits one into 30 + 70
    assert period_from_periods([100, 100, 200, 100, 30, 70, 100]) == (100.0, 2)
    # a glitch's piece at either end is cut off the span
    assert period_from_periods([20, 100, 100, 100, 100, 10]) == (100.0, 2)


def test_a_present_but_slow_signal_is_called_slow_not_stuck():
    hal, sim, sensor = rig(SimScene("black", 8.0, forced_frequency_hz=40.0), seed=2)
    with pytest.raises(SensorTimeout) as info:
        sensor.read_channel("r")
    message = str(info.value)
    assert "too slow" in message and "edges in" in message
    assert "stuck" not in message and "stays LOW" not in message
