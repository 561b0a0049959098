"""The console's `color` command: the Pi's colour service, beside the serial link."""
from conftest import run_alex


def test_color_reads_and_classifies_on_the_sim_sensor():
    result = run_alex(["console", "alexpeer://", "--color-hal", "sim", "--script", "-"],
                      stdin="color 2\nping\n")
    assert result.returncode == 0, result.stderr
    readings = [line for line in result.stdout.splitlines() if line.startswith("color ")]
    assert len(readings) == 2
    for line in readings:
        # "color white  confidence 1.00  (white 1.00, black 0.00, green 0.00)":
        # the console's sim sensor faces a white card at 4 cm (SimScene's default)
        words = line.split()
        assert words[1] == "white" and words[2] == "confidence" and float(words[3]) >= 0.9, line
        memberships = dict((name, float(value)) for name, value in
                           (part.split() for part in line.split("(")[1].rstrip(")").split(", ")))
        assert max(memberships, key=memberships.get) == "white", line
    assert "pong" in result.stdout


def test_the_console_s_color_service_names_each_card_the_sim_sensor_faces():
    """The service the console opens (device.color_service.make_color_service
    on the sim HAL), over every colour of Tab 4.1 at 4 cm: the colour read is
    the card's, so the console's `color` is not a constant."""
    import asyncio

    from device.color_service import make_color_service
    from device.hal.sim_tcs3200 import SimScene
    from shared.color import COLORS
    wrong = []
    for color in COLORS:
        service, sim = make_color_service(hal_name="sim", scene=SimScene(color))
        result = asyncio.run(service.read(publish=False))
        if result.color != color:
            wrong.append((color, result.color, result.confidence))
    assert not wrong, wrong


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
