#!/usr/bin/env python3
"""Cycles of the settings store (firmware_arduino/alex/src/settings_store.h) on
an ATmega328P in simavr, an AVR replay against shared/drive/settings_image.py,
and the store's flash and RAM.

Builds tools/bench/avr_settings/bench.cpp with avr-g++ (gcc-avr 5.4), with
storage.h over avr-libc's eeprom_read_block / eeprom_update_block, runs it in
simavr at 16 MHz and reports, timed with Timer1 at clk/1 minus the cost of an
empty measurement:
  decode   settings_decode of an image in RAM, per outcome (valid, and each
           check that can fail: blank, magic, version, CRC, range);
  load     settings_load: the same, reading the image from the EEPROM first;
  encode   settings_encode of a payload pair (valid, or a field out of range);
  save     settings_save (the two slots' rule, then the writes into the other
           slot): CPU cycles only, since simavr completes an EEPROM write at
           once; on the part each byte that changes takes ~3.3 ms.
It checks every outcome and hashes of the decoded payloads, the encoded images
and the EEPROM's two slots after each save against settings_image.py, so the figures are
of a path that gives the same bytes.

    python tools/bench/avr_settings.py [--opt='-Os'] [--json FILE] [--keep DIR]
Needs avr-g++, avr-size and simavr (Debian: gcc-avr avr-libc simavr).
"""
import json
import random
import re
import struct
import subprocess
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent.parent
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

from shared.drive import config  # noqa: E402
from shared.drive import settings_image as si  # noqa: E402
from shared.protocol import messages as m  # noqa: E402
from shared.protocol.crc16 import crc16  # noqa: E402
from avr_fuzzy_uno import parse_and_build, sizes, stats, tool  # noqa: E402  (this folder)

BENCH_DIR = Path(__file__).resolve().parent / "avr_settings"
SRC = REPO_ROOT / "firmware_arduino" / "alex" / "src"
DEFAULT_OPT = "-Os -mrelax"
GAINS = m.BY_NAME["SET_GAINS"]
PARAMS = m.BY_NAME["SET_PARAMS"]
OUTCOMES = {si.IMAGE_OK: "valid", si.IMAGE_BLANK: "blank", si.IMAGE_BAD_MAGIC: "magic",
            si.IMAGE_BAD_VERSION: "version", si.IMAGE_BAD_CRC: "crc",
            si.IMAGE_OUT_OF_RANGE: "range"}


def mix(h, v):
    return (h * 31 + v) & 0xFFFFFFFF


def random_pair(rng):
    gains = tuple(rng.randint(f[2], f[3]) for f in GAINS.fields)
    params = tuple(rng.randint(f[2], f[3]) for f in PARAMS.fields)
    return gains, params


def reseal(image):
    struct.pack_into("<H", image, si.CRC_OFFSET, crc16(image, 0, si.CRC_OFFSET))
    return bytes(image)


def inputs():
    rng = random.Random(11)
    valid = [si.encode(config.Gains.from_wire(g), config.DriveParams.from_wire(p))
             for g, p in [random_pair(rng) for _ in range(16)]]
    valid.insert(0, si.encode(config.DEFAULT_GAINS, config.DEFAULT_PARAMS))
    images = list(valid)
    images.append(b"\xff" * si.IMAGE_BYTES)
    for image in valid[:4]:
        bad = bytearray(image)
        bad[0] ^= 0x20
        images.append(reseal(bad))
        bad = bytearray(image)
        bad[3] ^= 0x01
        images.append(reseal(bad))
        bad = bytearray(image)
        bad[rng.randrange(si.HEADER_BYTES, si.CRC_OFFSET)] ^= 1 << rng.randrange(8)
        images.append(bytes(bad))
        bad = bytearray(image)
        bad[si.CRC_OFFSET - 1] = 0xFF   # pwm_deadband 255: outside 0..254, the last field
        images.append(reseal(bad))
    pairs = [(GAINS.pack(g), PARAMS.pack(p)) for g, p in [random_pair(rng) for _ in range(16)]]
    out_of_range = list(config.DEFAULT_GAINS.to_wire())
    out_of_range[0] = -1
    pairs.append((GAINS.pack(out_of_range), PARAMS.pack(config.DEFAULT_PARAMS.to_wire())))
    return images, pairs


def expected(images, pairs):
    checks = [si.check_of(image) for image in images]
    decoded = 0
    for image, check in zip(images, checks):
        if check == si.IMAGE_OK:
            gains, params = si.decode(image)
            for b in GAINS.pack(gains.to_wire()) + PARAMS.pack(params.to_wire()):
                decoded = mix(decoded, b)
    encoded = stored = 0
    eeprom = si.blank_eeprom()
    si.write_image(eeprom, images[-1])   # the last image the replay placed in the EEPROM
    slots = slice(si.SLOT_ADDRESSES[0], si.SLOT_ADDRESSES[1] + si.SLOT_BYTES)
    encode_checks = []
    for gains_bytes, params_bytes in pairs:
        try:
            image = si.encode(config.Gains.from_wire(GAINS.unpack(gains_bytes)),
                              config.DriveParams.from_wire(PARAMS.unpack(params_bytes)))
            encode_checks.append(si.IMAGE_OK)
            for b in image:
                encoded = mix(encoded, b)
            si.save(eeprom, image)
        except si.SettingsImageError as error:
            encode_checks.append(error.check)
        for b in eeprom[slots]:
            stored = mix(stored, b)
    return {"C": checks, "E": encode_checks, "H": decoded, "W": encoded, "V": stored}


def data_header(images, pairs):
    def rows(blobs):
        return ",\n".join("    {%s}" % ", ".join(str(b) for b in blob) for blob in blobs)
    return "\n".join([
        "// Generated by tools/bench/avr_settings.py -- do not edit.",
        "#include <avr/pgmspace.h>",
        "static const uint8_t N_IMAGES = %d;" % len(images),
        "static const uint8_t IMAGES[%d][%d] PROGMEM = {\n%s\n};"
        % (len(images), si.IMAGE_BYTES, rows(images)),
        "static const uint8_t N_PAIRS = %d;" % len(pairs),
        "static const uint8_t PAIRS[%d][%d] PROGMEM = {\n%s\n};"
        % (len(pairs), GAINS.size + PARAMS.size, rows(g + p for g, p in pairs)),
    ]) + "\n"


CORE_PROGRAM = """#include "%s"
#include <avr/eeprom.h>
void storage_read(uint16_t address, uint8_t *data, uint8_t n) {
    eeprom_read_block(data, (const void *)address, n);
}
void storage_write(uint16_t address, const uint8_t *data, uint8_t n) {
    eeprom_update_block(data, (void *)address, n);
}
uint8_t gains[alex_uno::SIZE_SET_GAINS], params[alex_uno::SIZE_SET_PARAMS];
volatile uint8_t out;
int main() {
    out = alex_uno::settings_load(gains, params);
    out = alex_uno::settings_save(gains, params);
    for (;;) {}
}
"""
EMPTY_PROGRAM = """#include <stdint.h>
uint8_t gains[%d], params[%d];
volatile unsigned char out;
int main() { out = gains[0]; out = params[0]; for (;;) {} }
""" % (GAINS.size, PARAMS.size)


def build_and_run(workdir, opt):
    images, pairs = inputs()
    workdir = Path(workdir)
    (workdir / "bench_data.h").write_text(data_header(images, pairs))
    source = workdir / "bench.cpp"
    source.write_text((BENCH_DIR / "bench.cpp").read_text().replace(
        '"../../../firmware_arduino/alex/src/settings_store.h"',
        '"%s"' % (SRC / "settings_store.h")))
    base = [tool("avr-g++"), "-mmcu=atmega328p", "-DF_CPU=16000000UL"] + opt.split() + [
        "-std=gnu++11", "-Wall", "-Wextra", "-Werror", "-fno-threadsafe-statics",
        "-I", str(workdir), "-I", str(BENCH_DIR.parent)]
    elf = workdir / "bench.elf"
    build = subprocess.run(base + ["-o", str(elf), str(source)], capture_output=True, text=True)
    if build.returncode != 0:
        sys.exit("avr-g++ failed:\n" + build.stderr)
    core = workdir / "core.cpp"
    core.write_text(CORE_PROGRAM % (SRC / "settings_store.h"))
    empty = workdir / "empty.cpp"
    empty.write_text(EMPTY_PROGRAM)
    for path in (core, empty):
        done = subprocess.run(base + ["-o", str(path.with_suffix(".elf")), str(path)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit("avr-g++ failed on %s:\n%s" % (path.name, done.stderr))
    core_size, empty_size = sizes(core.with_suffix(".elf")), sizes(empty.with_suffix(".elf"))
    run = subprocess.run([tool("simavr"), "-m", "atmega328p", "-f", "16000000", str(elf)],
                         capture_output=True, text=True, timeout=600)
    text = re.sub(r"\x1b\[[0-9;]*m", "", run.stdout + run.stderr)  # simavr colours its UART lines
    timings = {tag: [] for tag in "CLES"}
    checks = {tag: [] for tag in "CLES"}
    for tag, check, cycles in re.findall(r"\b([CLES]) (\d+) (\d+)", text):
        timings[tag].append((int(check), int(cycles)))
        checks[tag].append(int(check))
    got = {tag: int(value) for tag, value in re.findall(r"\b([HWV]) (\d+)\b", text)}
    got["C"], got["L"], got["E"], got["S"] = checks["C"], checks["L"], checks["E"], checks["S"]
    return {"timings": timings, "got": got, "want": expected(images, pairs),
            "core": (core_size[0] - empty_size[0], core_size[1] - empty_size[1]),
            "finished": re.search(r"\bZ\b", text) is not None, "simavr": run.stderr[-500:]}


def report_of(result, opt):
    t, got, want = result["timings"], result["got"], result["want"]
    if not result["finished"] or not t["C"]:
        sys.exit("no timings came back from simavr:\n" + result["simavr"])
    identical = (got["C"] == want["C"] and got["L"] == want["C"] and got["E"] == want["E"]
                 and got["S"] == want["E"] and all(got.get(k) == want[k] for k in "HWV"))
    report = {"opt": opt, "replay_bit_identical": identical,
              "store_flash_bytes": result["core"][0], "store_static_ram_bytes": result["core"][1]}
    for tag, name in (("C", "decode"), ("L", "load")):
        for check, outcome in sorted(OUTCOMES.items()):
            values = [c for k, c in t[tag] if k == check]
            if values:
                report["%s_%s" % (name, outcome)] = stats(values)
    for tag, name in (("E", "encode"), ("S", "save_cpu")):
        for check, outcome in ((si.IMAGE_OK, "valid"), (si.IMAGE_OUT_OF_RANGE, "range")):
            values = [c for k, c in t[tag] if k == check]
            if values:
                report["%s_%s" % (name, outcome)] = stats(values)
    return report


def main(argv):
    args, result = parse_and_build(argv, __doc__.split("\n")[0], DEFAULT_OPT, build_and_run)
    report = report_of(result, args.opt)
    print("avr-g++ %s, ATmega328P in simavr at 16 MHz" % args.opt)
    print("replay bit-identical: %s" % report["replay_bit_identical"])
    for name in sorted(k for k in report if isinstance(report[k], dict)):
        s = report[name]
        print("%-20s min %6d  median %8.1f  max %6d  (n %d)"
              % (name, s["min"], s["median"], s["max"], s["n"]))
    print("the store (load + save + decode + encode + range checks + CRC): %d B flash, "
          "%d B static RAM" % (report["store_flash_bytes"], report["store_static_ram_bytes"]))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1, sort_keys=True) + "\n")
    if not report["replay_bit_identical"]:
        print("MISMATCH: got %s, want %s" % (result["got"], result["want"]))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
