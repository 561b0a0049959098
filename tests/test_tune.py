"""`alex tune`: relay autotune, the seed's 4-step method, step metrics (host/apps/tune.py)."""
import json

import pytest

from conftest import run_alex, require_module
from host.apps import tune
from shared.drive import config


@pytest.fixture(scope="module")
def forward_relay():
    return tune.relay_test("forward")


def test_relay_finds_a_stable_limit_cycle_on_flat_ground(forward_relay):
    r = forward_relay
    assert r.reliable, r.warnings
    assert r.cycles >= tune.MIN_CYCLES
    assert r.osc_amplitude_ticks >= tune.MIN_AMPLITUDE_TICKS
    assert r.period_spread <= 0.25
    # A physically sensible loop: a PWM-per-tick gain and a period of a tenth
    # of a second or more (the motor's mechanical time constant).
    assert 5.0 < r.ku < 500.0
    assert 6 <= r.pu_ticks <= 200


def test_relay_is_deterministic_and_repeats_across_seeds(forward_relay):
    again = tune.relay_test("forward")
    assert (again.ku, again.pu_ticks) == (forward_relay.ku, forward_relay.pu_ticks)
    other = tune.relay_test("forward", amplitude=forward_relay.amplitude_pwm, seed=7)
    # Another encoder phase: the same limit cycle within a tick or two.
    assert other.pu_ticks == pytest.approx(forward_relay.pu_ticks, rel=0.2)
    assert other.ku == pytest.approx(forward_relay.ku, rel=0.35)


def test_relay_works_for_steering():
    r = tune.relay_test("steering")
    assert r.reliable, r.warnings
    assert r.ku > 0 and r.pu_ticks >= tune.MIN_PERIOD_TICKS


def test_printed_gains_follow_tab_2_2(tmp_path, forward_relay):
    out = tmp_path / "relay.json"
    result = run_alex(["tune", "relay", "--axis", "forward", "--json", str(out)])
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    ku, pu = data["ku_pwm_per_tick"], data["pu_ticks"]
    assert (ku, pu) == (forward_relay.ku, forward_relay.pu_ticks)
    g = data["gains"]
    # Tab 2-2 with Pu in control ticks (per-tick gains: ki = Kp dt / Ti, kd = Kp Td / dt).
    assert g["P"]["kp"] == pytest.approx(0.50 * ku)
    assert g["PI"]["kp"] == pytest.approx(0.45 * ku)
    assert g["PI"]["ki"] == pytest.approx(1.2 * 0.45 * ku / pu)
    assert g["PID"]["kp"] == pytest.approx(0.60 * ku)
    assert g["PID"]["ki"] == pytest.approx(2 * 0.60 * ku / pu)
    assert g["PID"]["kd"] == pytest.approx(0.60 * ku * pu / 8)
    # Tyreus-Luyben: Kp = Ku/2.2, Ti = 2.2 Pu, Td = Pu/6.3.
    assert g["TL-PID"]["kp"] == pytest.approx(ku / 2.2)
    assert g["TL-PID"]["ki"] == pytest.approx(ku / 2.2 / (2.2 * pu))
    assert g["TL-PID"]["kd"] == pytest.approx(ku / 2.2 * pu / 6.3)
    # The printed table shows the same numbers.
    assert "PID" in result.stdout and f"{0.6 * ku:9.3f}" in result.stdout


def test_tiny_amplitude_gives_the_quantisation_warning_and_no_gains(tmp_path):
    out = tmp_path / "relay.json"
    result = run_alex(["tune", "relay", "--axis", "forward", "--amplitude", "20",
                       "--json", str(out)])
    assert result.returncode == 1
    assert "warning: QUANTISATION" in result.stdout
    assert "no gains" in result.stdout
    data = json.loads(out.read_text())
    assert data["gains"] is None and not data["reliable"]
    assert "QUANTISATION" in [w["name"] for w in data["warnings"]]
    assert data["oscillation_amplitude_ticks"] < tune.MIN_AMPLITUDE_TICKS


def test_analyse_cycle_on_a_known_wave():
    wave = [(-3, -1, 1, 3, 3, 1, -1, -3)[i % 8] for i in range(80)]
    periods, amplitudes = tune.analyse_cycle(wave)
    assert set(periods) == {8} and set(amplitudes) == {3.0}


class _Trace:
    pass


def test_step_metrics_on_a_hand_made_response():
    t = _Trace()
    t.time_ms = [10 * i for i in range(12)]
    # target 100: 0, 20 ... overshoot to 110, back to 100 for good at 80 ms
    t.left = t.right = [0, 5, 20, 60, 95, 110, 104, 101, 100, 100, 100, 100]
    t.reference = t.left
    t.left_pwm = t.right_pwm = [0] * 12
    t.target_ticks = 100
    m = tune.step_metrics(t, band_ticks=2)
    assert m["rise_ms"] == 40 - 20          # 10 % at 20 ms, 90 % at 40 ms
    assert m["overshoot_pct"] == pytest.approx(10.0)
    assert m["settling_ms"] == 70           # |e| <= 2 from 70 ms on
    assert m["steady_state_error_ticks"] == 0


def test_metrics_of_a_real_step_are_consistent():
    trace = tune.run_step(config.AXIS_FORWARD, (12.0, 0.25, 4.0))
    m = tune.step_metrics(trace)
    assert m["overshoot_pct"] >= 0
    assert m["rise_ms"] > 0 and m["settling_ms"] >= m["rise_ms"]
    assert m["steady_state_error_ticks"] <= 5
    assert not m["disconnected"]


def test_metrics_cli_and_plot(tmp_path, capsys):
    require_module("matplotlib")
    from host.cli import main
    png = tmp_path / "err.png"
    out = tmp_path / "m.json"
    assert main(["tune", "metrics", "--axis", "steering", "--gains", "12,0.25,4",
                 "--angle", "90", "--plot", str(png), "--json", str(out)]) == 0
    assert "overshoot" in capsys.readouterr().out and png.stat().st_size > 1000
    data = json.loads(out.read_text())
    assert data["settling_ms"] >= data["rise_ms"] > 0 and data["overshoot_pct"] >= 0


def test_four_step_follows_the_seed_method():
    records = tune.four_step("forward")
    assert [r.number for r in records] == [1, 2, 3, 4]
    assert [r.marker for r in records] == ["▲", "▼", "▲", "▲"]
    kp1 = records[0].pid[0]
    assert records[1].pid == (kp1 / 2.0, 0.0, 0.0)
    assert records[2].pid[0] == kp1 / 2.0 and records[2].pid[1] > 0
    assert records[3].pid[:2] == records[2].pid[:2]
    # Step 1 stopped at the first Kp that oscillates, the one before did not;
    # or no Kp up to the ladder's top (the Uno's limit) oscillates, and it says so.
    at = tune.KP_LADDER.index(kp1)
    if at:
        before = tune.run_step(config.AXIS_FORWARD, (tune.KP_LADDER[at - 1], 0, 0))
        assert not tune.oscillates(before)
    if "no oscillation up to" in records[0].text:
        assert kp1 == tune.KP_LADDER[-1]
        assert not tune.oscillates(tune.run_step(config.AXIS_FORWARD, (kp1, 0, 0)))
    else:
        assert tune.oscillates(tune.run_step(config.AXIS_FORWARD, (kp1, 0, 0)))
    # Step 3's Ki corrects the offset to within a tick.
    assert records[2].metrics["steady_state_error_ticks"] <= 1
    table = tune.format_step_table(records, "forward")
    assert "| Forward Controller | Kp_f | %g▲ |" % kp1 in table


@pytest.mark.parametrize("args, fragment", [
    (["tune", "metrics", "--axis", "forward", "--gains", "1,2"], "three numbers"),
    (["tune", "metrics", "--axis", "forward", "--gains", "1,x,2"], "three numbers"),
    (["tune", "metrics", "--axis", "forward", "--gains", "1,-1,2"], "must be a finite"),
    (["tune", "metrics", "--axis", "steering", "--gains", "1,0,0", "--distance", "10"],
     "--distance is for --axis forward"),
    (["tune", "relay", "--axis", "forward", "--amplitude", "999"], "--amplitude must be"),
    (["tune", "relay", "--axis", "forward", "--amplitude", "big"], "--amplitude takes"),
    (["compare", "--courses", "0"], "--courses must be"),
    (["compare", "--jobs", "0"], "--jobs must be"),
])
def test_bad_arguments_exit_2_with_one_line(args, fragment):
    result = run_alex(args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and fragment in lines[0], result.stderr


def test_unknown_axis_is_a_usage_error():
    result = run_alex(["tune", "relay", "--axis", "sideways"])
    assert result.returncode == 2 and "--axis" in result.stderr
