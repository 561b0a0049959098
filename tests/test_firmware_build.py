"""The Uno firmware's AVR build (firmware_arduino/Makefile on Debian's
arduino-mk) and `alex firmware build|size|flash|cycles`:
  * a clean build of the whole sketch (the real robot.h, the hardware layer,
    the Arduino core) succeeds, and our files give no warning under
    -Wall -Wextra (the core's own warnings are not ours);
  * the firmware fits the Uno (32,256 B of flash under optiboot, 2,048 B of
    SRAM), and the project's budget holds: flash <= 24,576 B, static RAM
    (.data + .bss) <= 1,024 B, and >= 512 B of stack headroom at the static
    worst case (host/firmware/stack_depth.py); the figures printed;
  * `alex firmware size` agrees with the HEX's bytes and avr-size, shows
    used, free and the percentage of the Uno's limits, exits 0 when the
    firmware fits and with a one-line error when it does not;
  * the CLI's failures are one line on stderr and exit 2: avrdude or the
    build tools missing, no port given and none found, no board answering,
    no ELF, the simavr harness absent.
"""
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO_ROOT, in_ci, require_tool, run_alex
from host import cli
from host.firmware import build, stack_depth

FIRMWARE = REPO_ROOT / "firmware_arduino"
OUR_SOURCES = sorted([FIRMWARE / "alex" / "alex.ino"]
                     + list((FIRMWARE / "alex" / "src" / "hal").glob("*.cpp")))


def require_path(path, why):
    if Path(path).exists():
        return
    reason = "%s not found: %s" % (path, why)
    if in_ci():
        pytest.fail(reason + " (CI=true: a missing tool is a failure, not a skip)")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def avr_build(tmp_path_factory):
    """A clean build into a fresh OBJDIR (the user's build/ is not touched)."""
    require_tool("make", "apt-get install make")
    require_tool("avr-g++", "apt-get install gcc-avr avr-libc")
    require_tool("avr-size", "apt-get install binutils-avr")
    require_path(build.ARDUINO_MK, "apt-get install arduino-mk")
    require_path(build.ARDUINO_CORE, "apt-get install arduino-core-avr")
    objdir = tmp_path_factory.mktemp("avr_build")
    result = subprocess.run(["make", "-C", str(FIRMWARE), "OBJDIR=%s" % objdir],
                            capture_output=True, text=True, timeout=600)
    return objdir, result


def test_avr_build_succeeds_and_leaves_the_elf_and_hex(avr_build):
    objdir, result = avr_build
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    assert (objdir / "alex.elf").is_file()
    assert (objdir / "alex.hex").is_file()


def test_no_warning_in_our_files_under_wall_wextra(avr_build):
    objdir, result = avr_build
    assert result.returncode == 0, result.stderr[-4000:]
    log = result.stdout + result.stderr
    # Each of our sources was compiled, with -Wall -Wextra on its command line.
    for source in OUR_SOURCES:
        relative = source.relative_to(FIRMWARE).as_posix()
        lines = [line for line in log.splitlines()
                 if line.startswith("/usr/bin/avr-g++") and line.endswith(" " + relative
                                                                          + " -o " + str(
                                                                              objdir / relative)
                                                                          + ".o")]
        assert len(lines) == 1, relative
        assert " -Wall " in lines[0] and " -Wextra" in lines[0], lines[0]
    # Any warning that does not come from the Arduino core is ours.
    core = str(build.ARDUINO_DIR)
    ours = [line for line in log.splitlines() if re.search(r"\bwarning\b", line, re.I)
            and not line.startswith(core) and "--no-change-warnings" not in line]
    assert ours == [], "\n".join(ours)


# The project's budget (docs/benchmarks.md, "The Uno sketch"): what the
# firmware may take of the Uno, leaving room for the features students add.
# Its goals, flash <= 20,480 B and static RAM <= 768 B, are reported there with
# today's figures, not asserted.
FLASH_BUDGET_BYTES = 24 * 1024           # 75 % of the Uno's 32 KB
RAM_BUDGET_BYTES = 1024                  # .data + .bss
STACK_HEADROOM_BUDGET_BYTES = 512        # SRAM left at the stack's static worst case


def sizes_of(avr_build):
    objdir, result = avr_build
    assert result.returncode == 0, result.stderr[-4000:]
    return build.elf_sizes(objdir / "alex.elf")


def test_the_firmware_fits_the_uno(avr_build, capsys):
    """What must hold for the firmware to be flashed and run at all."""
    sizes = sizes_of(avr_build)
    with capsys.disabled():
        print("\nUno firmware: flash %d B (.text %d + .data %d), static RAM %d B "
              "(.data %d + .bss %d + .noinit %d)"
              % (sizes["flash"], sizes["text"], sizes["data"], sizes["ram"], sizes["data"],
                 sizes["bss"], sizes["noinit"]))
    assert sizes["flash"] <= build.UNO_FLASH_BYTES == 32256, sizes
    assert sizes["ram"] <= build.UNO_RAM_BYTES == 2048, sizes
    assert build.size_report(sizes)["fits"]


def test_flash_within_the_budget(avr_build):
    sizes = sizes_of(avr_build)
    assert sizes["flash"] <= FLASH_BUDGET_BYTES, sizes


def test_static_ram_within_the_budget(avr_build):
    sizes = sizes_of(avr_build)
    assert sizes["noinit"] == 0, sizes          # else the budget's .data + .bss misses some
    assert sizes["data"] + sizes["bss"] <= RAM_BUDGET_BYTES, sizes


def test_stack_headroom_at_the_static_worst_case(avr_build, capsys):
    """headroom = 2,048 - (.data + .bss) - the static worst case, computed
    from the ELF's call graph (host/firmware/stack_depth.py)."""
    objdir, _ = avr_build
    require_tool("avr-objdump", "apt-get install binutils-avr")
    sizes = sizes_of(avr_build)
    report = stack_depth.stack_report(objdir / "alex.elf", sizes["ram"])
    headroom_bytes = build.UNO_RAM_BYTES - (sizes["data"] + sizes["bss"]) - report["worst_bytes"]
    with capsys.disabled():
        print("\nstack: worst %d B (reset path %d B: %s; interrupt %d B: %s), headroom %d B"
              % (report["worst_bytes"], report["reset_path_bytes"],
                 " -> ".join(report["reset_path"][-3:]), report["interrupt_bytes"],
                 " -> ".join(report["interrupt_path"]), headroom_bytes))
    assert report["headroom_bytes"] == headroom_bytes
    # the deepest path starts at reset and goes through main; a handler sits on top
    assert report["reset_path"][0] == "__ctors_end" and "main" in report["reset_path"]
    assert report["interrupt_path"][0].startswith("__vector_")
    assert report["worst_bytes"] == report["reset_path_bytes"] + report["interrupt_bytes"]
    # a path's bytes are its frames and at most 2 B of return address per step
    # (and the interrupt's own 2 B)
    for frames, total_bytes, extra in ((report["reset_frames_bytes"], report["reset_path_bytes"], 0),
                                       (report["interrupt_frames_bytes"],
                                        report["interrupt_bytes"], 2)):
        assert sum(frames) + extra <= total_bytes <= sum(frames) + extra + 2 * len(frames)
    assert headroom_bytes >= STACK_HEADROOM_BUDGET_BYTES, report


def hex_data_bytes(path):
    """Data bytes in an Intel HEX file: what avrdude writes to the flash."""
    total = 0
    for line in Path(path).read_text().split():
        assert line.startswith(":"), line
        record = bytes.fromhex(line[1:])
        assert sum(record) & 0xFF == 0, line         # the record's checksum
        if record[3] == 0x00:
            total += record[0]
    return total


def test_size_command_agrees_with_the_hex_and_berkeley_figures(avr_build):
    objdir, result = avr_build
    assert result.returncode == 0, result.stderr[-4000:]
    elf = objdir / "alex.elf"
    out = run_alex(["firmware", "size", "--elf", str(elf), "--json"])
    report = json.loads(out.stdout)
    assert out.returncode == 0 and out.stderr == "", out.stderr    # it fits the Uno
    assert report["fits"] and report["misfits"] == []
    assert report["flash_bytes"] == hex_data_bytes(objdir / "alex.hex")
    berkeley = subprocess.run(["avr-size", "-B", str(elf)], capture_output=True, text=True,
                              timeout=60).stdout.splitlines()[1].split()
    text, data, bss = (int(v) for v in berkeley[:3])
    # Berkeley counts .noinit inside bss on the AVR; -A lists it apart.
    assert report["sections"]["text"] == text
    assert report["ram_bytes"] == data + bss
    assert report["flash_limit_bytes"] == 32256 and report["ram_limit_bytes"] == 2048
    assert report["flash_free_bytes"] == 32256 - report["flash_bytes"]
    assert report["ram_free_bytes"] == 2048 - report["ram_bytes"]
    assert report["flash_used_percent"] == round(100.0 * report["flash_bytes"] / 32256, 1)
    assert report["ram_used_percent"] == round(100.0 * report["ram_bytes"] / 2048, 1)
    stack = report["stack"]
    assert stack["headroom_bytes"] == 2048 - report["ram_bytes"] - stack["worst_bytes"]
    text_out = run_alex(["firmware", "size", "--elf", str(elf)])
    assert text_out.returncode == 0, text_out.stderr
    lines = text_out.stdout.splitlines()
    assert lines[0] == str(elf)
    assert lines[1].startswith("flash ") and "%d B used of 32256 B (%.1f %%), %d B free" % (
        report["flash_bytes"], report["flash_used_percent"], report["flash_free_bytes"]) in lines[1]
    assert lines[2].startswith("static RAM ") and "%d B used of 2048 B (%.1f %%), %d B free" % (
        report["ram_bytes"], report["ram_used_percent"], report["ram_free_bytes"]) in lines[2]
    assert lines[3].startswith("stack: worst %d B, headroom %d B"
                               % (stack["worst_bytes"], stack["headroom_bytes"])), lines[3]
    # what users see names no budget of ours and no issue
    for word in ("budget", "issue", "goal"):
        assert word not in text_out.stdout.lower() and word not in out.stdout.lower()


def sizes_for(flash_bytes, ram_bytes):
    return {"text": flash_bytes, "data": 0, "bss": ram_bytes, "noinit": 0,
            "flash": flash_bytes, "ram": ram_bytes}


def test_size_report_board_edges():
    at = build.size_report(sizes_for(32256, 2048))
    assert at["fits"] and at["flash_free_bytes"] == 0 and at["ram_free_bytes"] == 0
    assert at["flash_used_percent"] == 100.0 and build.fit_error(at) is None
    over_flash = build.size_report(sizes_for(32257, 0))
    assert not over_flash["fits"] and over_flash["flash_free_bytes"] == -1
    assert "flash 32257 B" in str(build.fit_error(over_flash))
    over_ram = build.size_report(sizes_for(0, 2049))
    assert not over_ram["fits"] and "static RAM 2049 B" in str(build.fit_error(over_ram))
    # the stack's static worst case must fit what static RAM leaves
    stack = {"worst_bytes": 1000, "reset_path_bytes": 990, "interrupt_bytes": 10}
    assert build.size_report(sizes_for(0, 1048), stack)["fits"]
    crowded = build.size_report(sizes_for(0, 1049), stack)
    assert not crowded["fits"] and "stack" in str(build.fit_error(crowded))
    # a stack the analysis cannot bound is shown, not counted as a misfit
    assert build.size_report(sizes_for(0, 1049), {"error": "recursion: f -> f"})["fits"]


def test_size_of_a_firmware_that_does_not_fit(monkeypatch, capsys):
    """The figures on stdout, then one named line on stderr and exit 2."""
    monkeypatch.setattr(build, "elf_sizes", lambda elf: sizes_for(40000, 900))
    monkeypatch.setattr(stack_depth, "bounded_or_error", lambda elf, ram_bytes: {
        "worst_bytes": 300, "reset_path_bytes": 290, "interrupt_bytes": 10,
        "headroom_bytes": 2048 - ram_bytes - 300})
    result = alex_in_process(["firmware", "size", "--elf", "big.elf"], capsys)
    one_line_error(result, "the firmware does not fit the Uno",
                   "flash 40000 B is over the 32256 B the bootloader leaves")
    assert "40000 B used of 32256 B (124.0 %), -7744 B free" in result.stdout
    assert "stack: worst 300 B, headroom 848 B" in result.stdout
    result = alex_in_process(["firmware", "size", "--elf", "big.elf", "--json"], capsys)
    assert json.loads(result.stdout)["fits"] is False
    one_line_error(result, "does not fit the Uno")


# -- the CLI's failures: one line, exit 2 -------------------------------------------------
def one_line_error(result, *words):
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("alex: error: "), lines[0]
    assert "Traceback" not in result.stderr
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def test_flash_without_avrdude(tmp_path):
    result = run_alex(["firmware", "flash", "--port", "/dev/null"], env={"PATH": str(tmp_path)})
    one_line_error(result, "avrdude not found", "apt-get install avrdude")


def test_build_without_the_toolchain(tmp_path):
    result = run_alex(["firmware", "build"], env={"PATH": str(tmp_path)})
    one_line_error(result, "avr-g++", "gcc-avr", "arduino-mk", "arduino-core-avr")


class _Captured:
    def __init__(self, code, out, err):
        self.returncode, self.stdout, self.stderr = code, out, err


def alex_in_process(args, capsys):
    code = cli.main(args)
    captured = capsys.readouterr()
    return _Captured(code, captured.out, captured.err)


def test_flash_with_no_port_given_and_none_found(tmp_path, monkeypatch, capsys):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    fake = bin_dir / "avrdude"          # must never run: the port is checked first
    fake.write_text("#!/bin/sh\nexit 99\n")
    fake.chmod(0o755)
    firmware_hex = tmp_path / "alex.hex"
    firmware_hex.write_text(":00000001FF\n")
    (tmp_path / "dev").mkdir()
    monkeypatch.setenv("PATH", str(bin_dir))
    monkeypatch.setattr(build, "DEV_DIR", tmp_path / "dev")
    result = alex_in_process(["firmware", "flash", "--hex", str(firmware_hex)], capsys)
    one_line_error(result, "no serial port given and none found", "--port")
    # Two candidates and no udev name: the user must choose.
    (tmp_path / "dev" / "ttyACM0").touch()
    (tmp_path / "dev" / "ttyUSB0").touch()
    result = alex_in_process(["firmware", "flash", "--hex", str(firmware_hex)], capsys)
    one_line_error(result, "several serial ports", "ttyACM0", "ttyUSB0")


def test_flash_when_no_board_answers(tmp_path):
    """A pty with nothing behind it stands for a port where no bootloader answers."""
    require_tool("avrdude", "apt-get install avrdude")
    firmware_hex = tmp_path / "alex.hex"
    firmware_hex.write_text(":0400000000000000FC\n:00000001FF\n")
    master, slave = os.openpty()
    port = os.ttyname(slave)
    try:
        result = run_alex(["firmware", "flash", "--port", port, "--hex",
                           str(firmware_hex), "--attempts", "1", "--timeout", "60"],
                          timeout=120)
    finally:
        os.close(master)
        os.close(slave)
    one_line_error(result, "no board answered on " + port)


def test_flash_a_port_that_does_not_exist(tmp_path):
    require_tool("avrdude", "apt-get install avrdude")
    firmware_hex = tmp_path / "alex.hex"
    firmware_hex.write_text(":00000001FF\n")
    result = run_alex(["firmware", "flash", "--port", str(tmp_path / "ttyACM7"), "--hex",
                       str(firmware_hex)], timeout=120)
    one_line_error(result, "cannot open", "ttyACM7")


def test_flash_and_size_without_a_build(tmp_path):
    result = run_alex(["firmware", "size", "--elf", str(tmp_path / "none.elf")])
    one_line_error(result, "no ELF at", "alex firmware build")
    if require_tool("avrdude", "apt-get install avrdude"):
        result = run_alex(["firmware", "flash", "--port", "/dev/null", "--hex",
                           str(tmp_path / "none.hex")])
        one_line_error(result, "no firmware at", "alex firmware build")


def test_cycles_without_the_harness(monkeypatch, capsys):
    # As if host/firmware/cycles.py were absent, whether or not it exists yet.
    monkeypatch.setitem(sys.modules, "host.firmware.cycles", None)
    result = alex_in_process(["firmware", "cycles"], capsys)
    one_line_error(result, "simavr harness is not built yet")


def test_cycles_dispatches_to_the_harness(monkeypatch, capsys):
    seen = []

    class Harness:
        @staticmethod
        def cycles_command(args):
            seen.append((args.elf, args.json))
            return 0
    monkeypatch.setitem(sys.modules, "host.firmware.cycles", Harness)
    result = alex_in_process(["firmware", "cycles", "--elf", "x.elf", "--json", "c.json"], capsys)
    assert result.returncode == 0, result.stderr
    assert seen == [("x.elf", "c.json")]


def test_size_lists_the_largest_symbols(avr_build):
    objdir, result = avr_build
    assert result.returncode == 0, result.stderr[-4000:]
    elf = objdir / "alex.elf"
    out = run_alex(["firmware", "size", "--elf", str(elf), "--json", "--symbols", "6"])
    symbols = json.loads(out.stdout)["symbols"]
    assert len(symbols) == 6
    sizes = [s["bytes"] for s in symbols]
    assert sizes == sorted(sizes, reverse=True) and sizes[0] > 0
    # The vectors and the robot are there under their own names.
    everything = build.largest_symbols(elf, 10000)
    names = [name for _, _, name in everything]
    assert any(name.startswith("__vector_") for name in names)
    assert sum(n for n, kind, _ in everything if kind in "Bb") <= json.loads(out.stdout)["ram_bytes"]
    text_out = run_alex(["firmware", "size", "--elf", str(elf), "--symbols", "3"])
    assert len(text_out.stdout.splitlines()) == 4 + 3, text_out.stdout
