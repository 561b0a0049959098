"""Building, sizing and flashing the Uno firmware (firmware_arduino/).

build_firmware() runs `make -C firmware_arduino` (Debian's arduino-mk on
gcc-avr); elf_sizes() reads avr-size's section table and size_report() sets
it against what the Uno holds (host/firmware/stack_depth.py adds the stack's
static worst case); flash() runs avrdude against the Uno's bootloader.
Each missing tool or failure is a FirmwareError: one line that says what to
install or check.
"""
import glob
import os
import re
import shutil
import subprocess
from pathlib import Path

from shared.errors import AlexError

REPO_ROOT = Path(__file__).resolve().parent.parent.parent
FIRMWARE_DIR = REPO_ROOT / "firmware_arduino"
ELF = FIRMWARE_DIR / "build" / "alex.elf"
HEX = FIRMWARE_DIR / "build" / "alex.hex"
ARDUINO_DIR = Path("/usr/share/arduino")
ARDUINO_MK = ARDUINO_DIR / "Arduino.mk"
ARDUINO_CORE = ARDUINO_DIR / "hardware" / "arduino" / "avr" / "cores" / "arduino"
BUILD_PACKAGES = "make gcc-avr avr-libc arduino-core-avr arduino-mk"

# What the Uno holds: 32 KB of flash less the 512 B of its optiboot
# bootloader, and 2 KB of SRAM that static data (.data + .bss + .noinit) and
# the stack share.
UNO_FLASH_BYTES = 32 * 1024 - 512
UNO_RAM_BYTES = 2048
BOARD = "the Uno"

BUILD_TIMEOUT_S = 600
FLASH_TIMEOUT_S = 120
# Where flash looks for a board when no --port is given: the udev rule's stable
# name (tools/99-alex-uno.rules) first, then the kernel's USB serial names.
DEV_DIR = Path("/dev")
PORT_PATTERNS = ("alex-uno", "ttyACM*", "ttyUSB*")


class FirmwareError(AlexError):
    """A firmware build, size or flash step cannot go on: a missing tool, a
    failed build, no board."""


def _tool(name, install):
    path = shutil.which(name)
    if not path:
        raise FirmwareError("%s not found: install it (apt-get install %s)" % (name, install))
    return path


# -- build ---------------------------------------------------------------------------
def check_build_tools():
    """The tools `make -C firmware_arduino` needs, or a FirmwareError naming
    the Debian packages."""
    missing = [name for name in ("make", "avr-g++", "avr-gcc", "avr-size", "avr-objcopy")
               if not shutil.which(name)]
    if not ARDUINO_MK.is_file():
        missing.append(str(ARDUINO_MK))
    if not ARDUINO_CORE.is_dir():
        missing.append(str(ARDUINO_CORE))
    if missing:
        raise FirmwareError("cannot build the firmware: %s missing (apt-get install %s)"
                            % (", ".join(missing), BUILD_PACKAGES))


def build_firmware(verbose=False, timeout_s=BUILD_TIMEOUT_S, target=None):
    """Runs make; returns the ELF's path. With verbose, make's output goes
    straight to the terminal; else it is kept and, on failure, its last lines
    are returned in the error's `output` attribute."""
    check_build_tools()
    command = ["make", "-C", str(FIRMWARE_DIR)] + ([target] if target else [])
    try:
        if verbose:
            result = subprocess.run(command, timeout=timeout_s)
            output = ""
        else:
            result = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s)
            output = result.stdout + result.stderr
    except subprocess.TimeoutExpired:
        raise FirmwareError("make did not finish within %d s" % timeout_s) from None
    if result.returncode != 0:
        error = FirmwareError("make -C firmware_arduino failed (exit %d)%s"
                              % (result.returncode, "" if verbose else ": its output is above"))
        error.output = "\n".join(output.splitlines()[-60:])
        raise error
    if not ELF.is_file() or not HEX.is_file():
        raise FirmwareError("make succeeded but left no %s and %s"
                            % (ELF.relative_to(REPO_ROOT), HEX.relative_to(REPO_ROOT)))
    return ELF


# -- size ----------------------------------------------------------------------------
def elf_sizes(elf=ELF):
    """Bytes per section of the ELF (avr-size -A): text, data, bss, noinit,
    and the totals flash (text + data: the data's initial values live in
    flash) and ram (data + bss + noinit: static RAM before the stack)."""
    elf = Path(elf)
    if not elf.is_file():
        raise FirmwareError("no ELF at %s: run `alex firmware build` first" % elf)
    avr_size = _tool("avr-size", "binutils-avr")
    try:
        result = subprocess.run([avr_size, "-A", str(elf)], capture_output=True, text=True,
                                timeout=60)
    except subprocess.TimeoutExpired:
        raise FirmwareError("avr-size did not finish within 60 s") from None
    if result.returncode != 0:
        raise FirmwareError("avr-size cannot read %s: %s"
                            % (elf, (result.stderr.strip().splitlines() or ["?"])[-1]))
    sections = {}
    for line in result.stdout.splitlines():
        match = re.match(r"^\.(\w+)\s+(\d+)\s+\d+\s*$", line)
        if match:
            sections[match.group(1)] = int(match.group(2))
    sizes = {name: sections.get(name, 0) for name in ("text", "data", "bss", "noinit")}
    if not sizes["text"]:
        raise FirmwareError("%s has no .text section: not an AVR program" % elf)
    sizes["flash"] = sizes["text"] + sizes["data"]
    sizes["ram"] = sizes["data"] + sizes["bss"] + sizes["noinit"]
    return sizes


def largest_symbols(elf=ELF, count=20):
    """The count largest symbols of the ELF, largest first: (bytes, kind, name)
    from avr-nm --size-sort -C; kind is nm's letter (T/t code, B/b RAM, D/d
    initialised data)."""
    avr_nm = _tool("avr-nm", "binutils-avr")
    try:
        result = subprocess.run([avr_nm, "--size-sort", "-C", "-r", "-S", str(elf)],
                                capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        raise FirmwareError("avr-nm did not finish within 60 s") from None
    if result.returncode != 0:
        raise FirmwareError("avr-nm cannot read %s: %s"
                            % (elf, (result.stderr.strip().splitlines() or ["?"])[-1]))
    symbols = []
    for line in result.stdout.splitlines():
        match = re.match(r"^[0-9a-f]+ ([0-9a-f]+) (\w) (.+)$", line)
        if match:
            symbols.append((int(match.group(1), 16), match.group(2), match.group(3)))
    return symbols[:count]


def _percent(used, limit):
    return round(100.0 * used / limit, 1)


def size_report(sizes, stack=None):
    """The figures against the Uno's flash and RAM, as a dict ready for JSON:
    used, free and the percentage of each; with `stack` (stack_depth's report,
    or {"error": why} when it could not bound it) the RAM left above static
    data after the stack's static worst case. `misfits` says what does not
    fit the board, and `fits` is whether nothing."""
    flash_bytes, ram_bytes = sizes["flash"], sizes["ram"]
    report = {
        "sections": {name: sizes[name] for name in ("text", "data", "bss", "noinit")},
        "flash_bytes": flash_bytes, "flash_limit_bytes": UNO_FLASH_BYTES,
        "flash_free_bytes": UNO_FLASH_BYTES - flash_bytes,
        "flash_used_percent": _percent(flash_bytes, UNO_FLASH_BYTES),
        "ram_bytes": ram_bytes, "ram_limit_bytes": UNO_RAM_BYTES,
        "ram_free_bytes": UNO_RAM_BYTES - ram_bytes,
        "ram_used_percent": _percent(ram_bytes, UNO_RAM_BYTES),
    }
    misfits = []
    if flash_bytes > UNO_FLASH_BYTES:
        misfits.append("flash %d B is over the %d B the bootloader leaves"
                       % (flash_bytes, UNO_FLASH_BYTES))
    if ram_bytes > UNO_RAM_BYTES:
        misfits.append("static RAM %d B is over the %d B of SRAM" % (ram_bytes, UNO_RAM_BYTES))
    if stack is not None:
        report["stack"] = stack
        if "worst_bytes" in stack and ram_bytes <= UNO_RAM_BYTES \
                and ram_bytes + stack["worst_bytes"] > UNO_RAM_BYTES:
            misfits.append("the stack's static worst case %d B is over the %d B static RAM "
                           "leaves" % (stack["worst_bytes"], UNO_RAM_BYTES - ram_bytes))
    report["misfits"] = misfits
    report["fits"] = not misfits
    return report


def size_lines(report):
    lines = [
        "flash       %6d B used of %d B (%.1f %%), %d B free (.text %d + .data %d)"
        % (report["flash_bytes"], UNO_FLASH_BYTES, report["flash_used_percent"],
           report["flash_free_bytes"], report["sections"]["text"], report["sections"]["data"]),
        "static RAM  %6d B used of %d B (%.1f %%), %d B free (.data %d + .bss %d + .noinit %d)"
        % (report["ram_bytes"], UNO_RAM_BYTES, report["ram_used_percent"],
           report["ram_free_bytes"], report["sections"]["data"], report["sections"]["bss"],
           report["sections"]["noinit"]),
    ]
    return lines


def fit_error(report):
    """A FirmwareError of one line when the sketch does not fit the board."""
    if report["fits"]:
        return None
    return FirmwareError("the firmware does not fit %s: %s" % (BOARD, "; ".join(report["misfits"])))


# -- flash ---------------------------------------------------------------------------
def find_ports(dev_dir=None):
    """Candidate serial ports for an Uno, the udev rule's name first."""
    dev_dir = Path(dev_dir or DEV_DIR)
    found = []
    for pattern in PORT_PATTERNS:
        for path in sorted(glob.glob(str(dev_dir / pattern))):
            if os.path.realpath(path) not in [os.path.realpath(p) for p in found]:
                found.append(path)
    return found


def choose_port(port=None, dev_dir=None):
    if port:
        return port
    found = find_ports(dev_dir)
    if not found:
        raise FirmwareError("no serial port given and none found (looked for %s in %s): "
                            "plug the Uno in, or give --port"
                            % (", ".join(PORT_PATTERNS), dev_dir or DEV_DIR))
    if len(found) > 1 and not found[0].endswith("alex-uno"):
        raise FirmwareError("several serial ports found (%s): choose one with --port"
                            % ", ".join(found))
    return found[0]


def avrdude_command(avrdude, hex_path, port, attempts=None):
    command = [avrdude, "-c", "arduino", "-p", "m328p", "-b", "115200", "-P", str(port)]
    if attempts is not None:
        command += ["-x", "attempts=%d" % attempts]   # avrdude >= 7.0
    return command + ["-U", "flash:w:%s:i" % hex_path]


def flash(hex_path=HEX, port=None, attempts=None, timeout_s=FLASH_TIMEOUT_S, dev_dir=None):
    """Writes the HEX through the Uno's bootloader; returns the port used."""
    avrdude = _tool("avrdude", "avrdude")
    hex_path = Path(hex_path)
    if not hex_path.is_file():
        raise FirmwareError("no firmware at %s: run `alex firmware build` first" % hex_path)
    port = choose_port(port, dev_dir)
    try:
        result = subprocess.run(avrdude_command(avrdude, hex_path, port, attempts),
                                capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        raise FirmwareError("avrdude did not finish within %d s on %s" % (timeout_s, port)) from None
    if result.returncode == 0:
        return port
    raise FirmwareError(explain_avrdude_failure(result.stderr, port, result.returncode))


def explain_avrdude_failure(stderr, port, code):
    if re.search(r"cannot open port|can't open device|ser_open\(\)", stderr):
        reason = re.search(r"(No such file or directory|Permission denied|Device or resource busy)",
                           stderr)
        hint = {"Permission denied": "add yourself to the dialout group",
                "Device or resource busy": "close the console or program using it"}.get(
                    reason.group(1) if reason else "", "is the Uno plugged in?")
        return "cannot open %s%s: %s" % (port, ": " + reason.group(1) if reason else "", hint)
    if re.search(r"not in sync|not responding|protocol expects sync", stderr):
        return ("no board answered on %s: avrdude got no reply from an Uno bootloader "
                "(check the port, the cable, and that no console holds it)" % port)
    last = [line for line in stderr.strip().splitlines() if line.strip()]
    return "avrdude failed on %s (exit %d): %s" % (port, code, last[-1] if last else "no output")
