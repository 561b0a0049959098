"""The console's `color` command: the Pi's colour service, beside the serial link."""
from conftest import run_alex


def test_color_reads_and_classifies_on_the_sim_sensor():
    result = run_alex(["console", "alexpeer://", "--color-hal", "sim", "--script", "-"],
                      stdin="color 2\nping\n")
    assert result.returncode == 0, result.stderr
    readings = [line for line in result.stdout.splitlines() if line.startswith("color ")]
    assert len(readings) == 2
    assert "confidence" in readings[0]
    assert "pong" in result.stdout


def test_color_without_a_usable_sensor_is_one_line_and_the_console_goes_on():
    result = run_alex(["console", "alexpeer://", "--color-hal", "lgpio", "--script", "-"],
                      stdin="color\nping\n")
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    assert any(line.startswith("color: ") and "lgpio" in line for line in lines)
    assert "pong" in result.stdout            # the link still works after the failure


def test_color_count_must_be_a_number():
    result = run_alex(["console", "alexpeer://", "--color-hal", "sim", "--script", "-"],
                      stdin="color many\n")
    assert result.returncode == 1
    assert "COUNT must be a whole number" in result.stderr
