"""Where the firmware keeps what the twin's trace shows.

The trace's brain columns (state, the encoder counts, the PWMs, the pose)
live in the sketch's one `alex_uno::Robot` object. Their offsets are not
guessed: avr-g++ computes them (offsetof) from the firmware's own headers,
firmware_arduino/alex/src/robot.h, in a probe object compiled once per
header content (and field list) and cached under firmware_arduino/build/cosim/. The ELF's
symbol table gives the object's address and size; a size that differs from
the headers' sizeof(Robot) means the ELF was built from other sources, a
named error (rebuild with `make -C firmware_arduino`).
"""
import hashlib
import json
import os
import shutil
import struct
import subprocess
import tempfile
from pathlib import Path

from shared.errors import AlexError

REPO_ROOT = Path(__file__).resolve().parents[3]
SOURCE_DIR = REPO_ROOT / "firmware_arduino" / "alex" / "src"
CACHE_DIR = REPO_ROOT / "firmware_arduino" / "build" / "cosim"
ROBOT_SYMBOL = "_ZL5robot"      # `static alex_uno::Robot robot;` in alex.ino (LTO adds a suffix)
COMPILE_TIMEOUT_S = 120
TOOLCHAIN_HINT = "apt-get install gcc-avr binutils-avr avr-libc"

# (name, offsetof expression, size in bytes, signed)
FIELDS = (
    ("state", "brain.state", 1, False),
    ("left_pwm", "brain.left_pwm", 2, True),
    ("right_pwm", "brain.right_pwm", 2, True),
    ("last_left", "brain.last_left", 4, True),
    ("last_right", "brain.last_right", 4, True),
    ("x_um", "brain.odometry.x_um", 4, True),
    ("y_um", "brain.odometry.y_um", 4, True),
    ("heading_mdeg", "brain.odometry.heading_mdeg", 4, True),
    # what `alex compare --firmware` measures a motion by (host/apps/compare.py)
    ("start_left", "brain.start_left", 4, True),
    ("start_right", "brain.start_right", 4, True),
    ("left_sign", "brain.left_sign", 1, True),
    ("right_sign", "brain.right_sign", 1, True),
    ("target_ticks", "brain.target_ticks", 4, True),
    ("profile_done", "brain.profile.done", 1, False),
    # the link watchdog's (tests/test_link_watchdog.py)
    ("last_rx_ms", "endpoint.last_rx_ms", 4, False),
    ("watchdog_stops", "watchdog_stops", 4, False),
)

_PROBE = """\
#include <stddef.h>
#include <stdint.h>
#include "robot.h"
// Only the section's bytes are read back (avr-objcopy), never linked or run.
extern const uint16_t alex_cosim_layout[] __attribute__((used, section(".alex_layout"))) = {
    (uint16_t)sizeof(alex_uno::Robot),
%s
};
"""


class FirmwareLayoutError(AlexError):
    """The firmware's Robot object cannot be located in the ELF."""


def _sources_digest():
    digest = hashlib.sha256(repr(FIELDS).encode())
    for path in sorted(SOURCE_DIR.glob("*.h")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def _tool(name):
    path = shutil.which(name)
    if not path:
        raise FirmwareLayoutError("%s is missing, so the firmware's memory layout cannot be "
                                  "computed: %s" % (name, TOOLCHAIN_HINT))
    return path


def robot_layout():
    """{'size': sizeof(Robot), field: (offset, size, signed), ...} from the headers."""
    if not (SOURCE_DIR / "robot.h").exists():
        raise FirmwareLayoutError("%s is missing: the co-simulation reads the firmware's "
                                  "Robot from its headers" % (SOURCE_DIR / "robot.h"))
    CACHE_DIR.mkdir(parents=True, exist_ok=True)
    cached = CACHE_DIR / ("layout-%s.json" % _sources_digest())
    if cached.exists():
        return _decode(json.loads(cached.read_text()))
    gxx, objcopy = _tool("avr-g++"), _tool("avr-objcopy")
    work = Path(tempfile.mkdtemp(dir=CACHE_DIR))   # several processes may probe at once
    probe, obj, raw = work / "probe.cpp", work / "probe.o", work / "probe.bin"
    probe.write_text(_PROBE % "\n".join(
        "    (uint16_t)offsetof(alex_uno::Robot, %s)," % expr for _, expr, _, _ in FIELDS))
    # -Werror=invalid-offsetof: Robot must stay standard-layout (robot.h), so
    # that these offsets are the language's, not a compiler's habit
    for command in ([gxx, "-mmcu=atmega328p", "-std=gnu++11", "-Os", "-Werror=invalid-offsetof",
                     "-I", str(SOURCE_DIR), "-c", str(probe), "-o", str(obj)],
                    [objcopy, "-O", "binary", "-j", ".alex_layout", str(obj), str(raw)]):
        try:
            done = subprocess.run(command, capture_output=True, text=True,
                                  timeout=COMPILE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise FirmwareLayoutError("%s took over %d s" % (command[0], COMPILE_TIMEOUT_S)) \
                from None
        if done.returncode != 0:
            tail = " | ".join((done.stderr or done.stdout).strip().splitlines()[-3:])
            raise FirmwareLayoutError("the layout probe of %s does not build: %s"
                                      % (SOURCE_DIR / "robot.h", tail))
    values = struct.unpack("<%dH" % (1 + len(FIELDS)), raw.read_bytes())
    record = {"size": values[0]}
    record.update({name: offset for (name, _, _, _), offset in zip(FIELDS, values[1:])})
    staged = work / "layout.json"
    staged.write_text(json.dumps(record))
    os.replace(staged, cached)
    shutil.rmtree(work, ignore_errors=True)
    return _decode(record)


def _decode(record):
    layout = {"size": record["size"]}
    for name, _, size, signed in FIELDS:
        layout[name] = (record[name], size, signed)
    return layout


def elf_symbol(path, prefix):
    """(address, size) of the first symbol whose name is prefix or prefix + '.'
    (LTO's '.lto_priv.N'); None if there is none. A 32-bit little-endian ELF."""
    data = Path(path).read_bytes()
    shoff, = struct.unpack_from("<I", data, 32)
    shentsize, shnum = struct.unpack_from("<HH", data, 46)
    sections = [struct.unpack_from("<IIIIIIIIII", data, shoff + i * shentsize)
                for i in range(shnum)]
    for _, kind, _, _, offset, size, link, _, _, entsize in sections:
        if kind != 2:           # SHT_SYMTAB
            continue
        strings = sections[link]
        str_base = strings[4]
        for i in range(size // (entsize or 16)):
            name_at, value, sym_size = struct.unpack_from("<III", data, offset + i * 16)
            end = data.index(b"\0", str_base + name_at)
            name = data[str_base + name_at:end].decode(errors="replace")
            if name == prefix or name.startswith(prefix + "."):
                return value, sym_size
    return None


def robot_fields(elf_path, data_offset=0x800000):
    """The Robot object's data-space address and the trace fields' layout."""
    layout = robot_layout()
    found = elf_symbol(elf_path, ROBOT_SYMBOL)
    if found is None:
        raise FirmwareLayoutError("%s has no %s symbol (the sketch's `static alex_uno::Robot "
                                  "robot`): is it ALEX's firmware? `make -C firmware_arduino`"
                                  % (elf_path, ROBOT_SYMBOL))
    address, size = found
    if size != layout["size"]:
        raise FirmwareLayoutError("%s's Robot is %d bytes but firmware_arduino/alex/src/robot.h "
                                  "gives %d: the ELF was built from other sources; rebuild it "
                                  "with `make -C firmware_arduino`" % (elf_path, size,
                                                                       layout["size"]))
    return address - data_offset, layout
