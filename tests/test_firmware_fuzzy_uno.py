"""The C++ port of the Uno's fuzzy-PID path (firmware_arduino/alex/src/):
its generated tables are fresh, and it replays every golden vector of
tests/vectors/fuzzy_pid_uno.json bit-identically under the host g++ with
AddressSanitizer and UBSan. The AVR cycle benchmark (tools/bench/avr_fuzzy_uno.py)
also replays the vectors on the simulated ATmega328P."""
import json
import subprocess
import sys

from conftest import REPO_ROOT, VECTORS_DIR, require_tool

SOURCE = REPO_ROOT / "firmware_arduino" / "test" / "replay_fuzzy_uno.cpp"
OPS = {"update": "U", "gains": "G", "configure": "F", "manual": "M", "auto": "A", "reset": "R"}


def vector_lines():
    data = json.loads((VECTORS_DIR / "fuzzy_pid_uno.json").read_text())
    lines = ["C " + " ".join(str(v) for v in row) for row in data["centroid"]]
    for case in data["cases"]:
        c = case["config"]
        lines.append("K %d " % c["pwm_limit"] + " ".join(str(v) for v in c["gains_q16"] + [
            c["ke_q16"], c["kec_q16"]] + c["scales_q16"] + [c["fuzzy"]]))
        for step in case["steps"]:
            lines.append(OPS[step[0]] + " " + " ".join(str(int(v)) for v in step[1:]))
    return lines, len(data["centroid"]) + sum(len(c["steps"]) for c in data["cases"])


def test_generated_tables_are_not_stale():
    result = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "gen_firmware_fuzzy_uno.py"),
                             "--check"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


def test_host_replay_under_sanitizers_is_bit_identical(tmp_path):
    gxx = require_tool("g++", "the host C++ compiler (apt-get install g++)")
    binary = tmp_path / "replay"
    build = subprocess.run([gxx, "-std=c++11", "-O1", "-g", "-Wall", "-Wextra", "-Werror",
                            "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                            "-o", str(binary), str(SOURCE)],
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr
    lines, expected = vector_lines()
    run = subprocess.run([str(binary)], input="\n".join(lines) + "\n", capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "CHECKED %d MISMATCHES 0" % expected in run.stdout, run.stdout[-2000:]
    assert run.stderr == "", run.stderr[-3000:]


def test_avr_replay_is_bit_identical_and_within_the_cycle_budget(tmp_path):
    """The golden vectors on a simulated ATmega328P (avr-g++ + simavr, which
    counts cycles deterministically): the same integers as shared/, and the
    full update within issue 8's budget (median <= 2,500, max <= 3,000)."""
    for name in ("avr-g++", "avr-size", "simavr"):
        require_tool(name, "apt-get install gcc-avr avr-libc simavr")
    report_path = tmp_path / "avr.json"
    run = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "bench" / "avr_fuzzy_uno.py"),
                          "--json", str(report_path)], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    report = json.loads(report_path.read_text())
    assert report["replay_bit_identical"] is True
    update = report["fuzzy_pid_update"]
    assert update["n"] > 1000
    assert update["median"] <= 2500, update
    assert update["max"] <= 3000, update
    pid = report["pid_step"]                       # the brain with the fuzzy layer off
    assert pid["n"] > 100
    assert pid["median"] <= 500, pid
