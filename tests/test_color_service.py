"""The colour service as an asyncio task on the sim back-end, on CPython and
under the real MicroPython binary."""
import asyncio

import pytest

from conftest import run_micropython
from device.color_service import ColorService, ColorServiceTimeout, result_to_dict
from device.hal.sim import SimHal
from device.hal.sim_tcs3200 import SimScene, SimTCS3200
from device.tcs3200 import TCS3200
from shared.color import make_classifier

PINS = {"s0": 17, "s1": 27, "s2": 22, "s3": 23, "out": 24}


def service_on(scene, offload=False):
    hal = SimHal(edge_jitter_us=2.0, seed=5)
    sim = SimTCS3200(hal, scene=scene, **PINS)
    return sim, ColorService(TCS3200(hal, **PINS), make_classifier("default"), offload=offload)


@pytest.mark.parametrize("offload", [False, True])
def test_read_on_request_classifies_and_publishes(offload):
    sim, service = service_on(SimScene("green", 3.0, noise=0.03), offload)
    seen = []
    service.on_result(seen.append)

    async def scenario():
        subscription = service.subscribe()
        result = await service.read()
        assert (await subscription.next(timeout_ms=100)) is result
        return result

    result = asyncio.run(scenario())
    assert result.color == "green" and result.error is None and seen == [result]
    data = result_to_dict(result)
    assert data["color"] == "green" and set(data["hz"]) == {"r", "g", "b", "clear"}
    # each of the readings fused into one result meets the 30 ms budget
    assert data["reading_us"] <= 30000 and data["readings"] == service.readings_per_result
    assert len(result.readings) == service.readings_per_result


def test_periodic_run_follows_the_scene_and_keeps_other_tasks_running():
    sim, service = service_on(SimScene("red", 5.0))

    async def scenario():
        subscription = service.subscribe()
        ticks = []

        async def other_task():
            for _ in range(5):
                ticks.append(1)
                await asyncio.sleep(0.001)

        runner = asyncio.create_task(service.run(period_ms=1, count=4))
        other = asyncio.create_task(other_task())
        colors = [(await subscription.next(timeout_ms=1000)).color for _ in range(2)]
        sim.scene.color = "blue"
        colors += [(await subscription.next(timeout_ms=1000)).color for _ in range(2)]
        await runner
        await other
        return colors, ticks

    colors, ticks = asyncio.run(scenario())
    assert colors[:2] == ["red", "red"] and colors[-1] == "blue"
    assert len(ticks) == 5 and not service.running


def test_sensor_fault_is_published_not_raised():
    sim, service = service_on(SimScene("red", 5.0, fault="no_signal"))
    result = asyncio.run(service.read())
    assert result.color == "unknown" and "no signal" in result.error


def test_subscription_times_out():
    sim, service = service_on(SimScene("red", 5.0))

    async def scenario():
        await service.subscribe().next(timeout_ms=20)

    with pytest.raises(ColorServiceTimeout):
        asyncio.run(scenario())


def test_same_task_under_micropython(micropython):
    script = """
import asyncio
from device.color_service import ColorService
from device.hal.sim import SimHal
from device.hal.sim_tcs3200 import SimScene, SimTCS3200
from device.tcs3200 import TCS3200
from shared.color import make_classifier
pins = {"s0": 17, "s1": 27, "s2": 22, "s3": 23, "out": 24}
hal = SimHal(edge_jitter_us=2.0, seed=5)
sim = SimTCS3200(hal, scene=SimScene("white", 4.0, noise=0.03), **pins)
service = ColorService(TCS3200(hal, **pins), make_classifier("default"))
async def main():
    sub = service.subscribe()
    task = asyncio.create_task(service.run(period_ms=1, count=2))
    a = await sub.next(timeout_ms=2000)
    b = await sub.next(timeout_ms=2000)
    await task
    print(service.offload, a.color, b.color, a.reading.time_us <= 30000 * service.readings_per_result)
asyncio.run(main())
"""
    result = run_micropython(micropython, script)
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.strip() == "False white white True"


def test_make_color_service_wires_hal_calibration_and_classifier(tmp_path, monkeypatch):
    from device.calibration import Calibration, save_calibration
    from device.color_service import make_color_service
    from shared.errors import ConfigError
    monkeypatch.setenv("ALEX_COLOR_CALIBRATION", str(tmp_path / "none.toml"))
    service, sim = make_color_service("sim", scene=SimScene("orange", 4.0), offload=False)
    assert service.calibration is None and asyncio.run(service.read()).color == "orange"
    with pytest.raises(ConfigError):
        make_color_service("sim", calibration_path=str(tmp_path / "missing.toml"))
    path = str(tmp_path / "cal.toml")
    model_white = SimTCS3200(SimHal(), scene=SimScene("white", 2.0), **PINS).model.channels_hz("white", 2.0)
    save_calibration(Calibration((0.0, 0.0, 0.0, 0.0), model_white), path)
    service, sim = make_color_service("sim", calibration_path=path, scene=SimScene("blue", 6.0),
                                      offload=False)
    result = asyncio.run(service.read())
    assert result.color == "blue" and result.normalised is not None


def test_device_run_prints_json_lines_on_the_sim(tmp_path):
    import json
    import subprocess
    import sys
    from conftest import REPO_ROOT
    env = {"PATH": "/usr/bin:/bin", "ALEX_COLOR_CALIBRATION": str(tmp_path / "none.toml"),
           "PYTHONPATH": str(REPO_ROOT)}
    result = subprocess.run([sys.executable, "-m", "device.run", "--hal", "sim", "--count", "2",
                             "--period-ms", "1"], capture_output=True, text=True, timeout=60,
                            env=env, cwd=str(REPO_ROOT))
    assert result.returncode == 0, result.stderr
    assert "Tab 4.1" in result.stderr                  # notes and errors go to stderr
    assert [json.loads(line)["sequence"] for line in result.stdout.splitlines()] == [1, 2]


@pytest.mark.parametrize("args, clue", [
    (["--period-ms", "abc"], "--period-ms must be"), (["--period-ms"], "needs"),
    (["--count", "0"], "at least 1"), (["--bogus"], "unknown argument '--bogus'"),
    (["--hal", "nope"], "unknown HAL back-end")])
def test_device_run_rejects_bad_arguments_on_stderr(tmp_path, args, clue):
    import subprocess
    import sys
    from conftest import REPO_ROOT
    env = {"PATH": "/usr/bin:/bin", "ALEX_COLOR_CALIBRATION": str(tmp_path / "none.toml"),
           "PYTHONPATH": str(REPO_ROOT)}
    result = subprocess.run([sys.executable, "-m", "device.run", *args], capture_output=True,
                            text=True, timeout=60, env=env, cwd=str(REPO_ROOT))
    assert result.returncode == 2 and clue in result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""


def test_a_result_is_the_mean_of_its_readings():
    from device.tcs3200 import mean_reading
    sim, single = service_on(SimScene("red", 5.0, noise=0.03), offload=False)
    single.readings_per_result = 1
    first, second = single.sensor.read(), single.sensor.read()
    mean = mean_reading([first, second])
    for index in range(4):
        expected = (first[index].frequency_hz + second[index].frequency_hz) / 2
        assert mean[index].frequency_hz == pytest.approx(expected)
        assert mean[index].period_us == pytest.approx(1e6 / expected)
    assert mean.time_us == first.time_us + second.time_us


def test_a_result_fuses_its_readings_by_the_classifiers_joint_likelihood():
    from device.tcs3200 import hz_tuple
    sim, service = service_on(SimScene("orange", 7.0, gain=0.7, noise=0.03, stray=0.03))
    service.readings_per_result = 3
    for _ in range(5):
        result = asyncio.run(service.read())
        expected = service.classifier.classify_readings_hz([hz_tuple(r)[:3] for r in result.readings])
        assert (result.color, result.confidence) == (expected.color, expected.confidence)
        assert len(result.readings) == 3


def test_readings_per_result_must_be_positive():
    sim, service = service_on(SimScene("red", 5.0), offload=False)
    with pytest.raises(ValueError, match="readings_per_result"):
        ColorService(service.sensor, service.classifier, readings_per_result=0)
