"""The C++ settings image (firmware_arduino/alex/src/settings_store.h, with the
generated settings_layout.h) against shared/drive/settings_image.py, under the
host g++ with AddressSanitizer and UBSan (firmware_arduino/test/
settings_host.cpp, over an array standing for the EEPROM):
  * the generated header is not stale;
  * the C++ encoder gives Python's bytes, in RAM and through storage_write,
    for many random gains and parameters, and refuses the same out-of-range
    ones, writing nothing then;
  * the C++ decoder, in RAM and through storage_read, accepts and rejects
    exactly as Python's, naming the same check, on valid and corrupted images;
  * settings_status maps checks to STATUS.settings as robot.py does;
  * the two slots: settings_find picks the slot settings_image.find does and
    settings_save leaves Python's bytes in both slots, write for write, over
    random slot states (valid, torn, blank, any generations, wrap-around);
  * the header builds for the ATmega328P with avr-g++, warning-free."""
import json
import random
import struct
import subprocess
import sys

import pytest

from conftest import REPO_ROOT, host_driver, require_tool
from shared.drive import config
from shared.drive import settings_image as si
from shared.protocol import messages as m
from shared.protocol.crc16 import crc16

SOURCE = REPO_ROOT / "firmware_arduino" / "test" / "settings_host.cpp"
SRC = REPO_ROOT / "firmware_arduino" / "alex" / "src"
GAINS = m.BY_NAME["SET_GAINS"]
PARAMS = m.BY_NAME["SET_PARAMS"]
TYPE_RANGE = {"B": (0, 0xFF), "b": (-0x80, 0x7F), "H": (0, 0xFFFF), "h": (-0x8000, 0x7FFF),
              "I": (0, 0xFFFFFFFF), "i": (-0x80000000, 0x7FFFFFFF)}
UNTOUCHED_GAINS = "a5" * GAINS.size
UNTOUCHED_PARAMS = "a5" * PARAMS.size


def test_generated_layout_is_not_stale():
    result = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "gen_firmware_settings.py"),
                             "--check"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    run_driver = host_driver(tmp_path_factory, SOURCE)

    def run(lines):
        out = run_driver(lines)
        assert len(out) == len(lines)          # one answer per line
        return out
    return run


def random_values(rng, spec, in_range):
    values = []
    for name, code, low, high in spec.fields:
        if rng.random() < in_range:
            values.append(rng.choice((low, high, rng.randint(low, high))))
        else:
            t_low, t_high = TYPE_RANGE[code]
            values.append(rng.choice((max(t_low, low - 1), min(t_high, high + 1),
                                      rng.randint(t_low, t_high))))
    return tuple(values)


def python_encode(gains, params):
    try:
        return si.IMAGE_OK, si.encode(config.Gains.from_wire(gains),
                                      config.DriveParams.from_wire(params))
    except si.SettingsImageError as error:
        return error.check, None


def test_the_encoder_gives_pythons_bytes_and_refuses_the_same_values(host):
    rng = random.Random(8)
    cases = [(config.DEFAULT_GAINS.to_wire(), config.DEFAULT_PARAMS.to_wire())]
    for _ in range(3000):
        in_range = rng.choice((1.0, 1.0, 0.97))
        cases.append((random_values(rng, GAINS, in_range), random_values(rng, PARAMS, in_range)))
    out = host(["E %s %s" % (GAINS.pack(g).hex(), PARAMS.pack(p).hex()) for g, p in cases])
    refused = 0
    for line, (gains, params) in zip(out, cases):
        check, image = python_encode(gains, params)
        if check == si.IMAGE_OK:
            # into an erased EEPROM: slot 0 (the old single image's place),
            # generation 0 (its byte stays erased), in three storage_writes
            # (the seal is erased: no unsealing write)
            assert line == "E 0 %s 0 %s 3 1" % (image.hex(), image.hex()), (gains, params)
        else:
            refused += 1
            assert check == si.IMAGE_OUT_OF_RANGE
            assert line == "E %d - %d %s 0 1" % (check, check, "ff" * si.IMAGE_BYTES), \
                (gains, params)
    assert 200 < refused < len(cases) - 2000   # both outcomes, many times


def corrupted(rng, image):
    """A damaged image and a label: flips, bytes, erasures, resealed faults."""
    image = bytearray(image)
    what = rng.randrange(9)
    if what == 0:
        return bytes(image), "valid"
    if what == 1:
        for _ in range(rng.randint(1, 4)):
            bit = rng.randrange(si.IMAGE_BYTES * 8)
            image[bit // 8] ^= 1 << (bit % 8)
        return bytes(image), "flips"
    if what == 2:
        image[rng.randrange(si.IMAGE_BYTES)] = rng.randrange(256)
        return bytes(image), "byte"
    if what == 3:
        blank = bytearray(b"\xff" * si.IMAGE_BYTES)
        if rng.random() < 0.5:
            blank[rng.randrange(si.IMAGE_BYTES)] = rng.randrange(255)
        return bytes(blank), "erased"
    if what == 4:
        cut = rng.randrange(si.IMAGE_BYTES)
        image[cut:] = b"\xff" * (si.IMAGE_BYTES - cut)   # a write cut short by a reset
        return bytes(image), "torn"
    if what == 5:
        image[0:2] = bytes(rng.randrange(256) for _ in range(2))
    elif what == 6:
        struct.pack_into("<H", image, 2, rng.randrange(0x10000))
    elif what == 7:
        spec, offset = rng.choice(((GAINS, si.GAINS_OFFSET), (PARAMS, si.PARAMS_OFFSET)))
        values = list(struct.unpack_from(spec.layout, image, offset))
        index = rng.randrange(len(values))
        values[index] = random_values(rng, spec, 0.0)[index]   # often outside its range
        struct.pack_into(spec.layout, image, offset, *values)
    else:
        image[rng.randrange(si.IMAGE_BYTES)] = rng.randrange(256)
    struct.pack_into("<H", image, si.CRC_OFFSET, crc16(image, 0, si.CRC_OFFSET))
    return bytes(image), "resealed"


def test_the_decoder_accepts_and_rejects_as_python_does(host):
    rng = random.Random(9)
    images = []
    for _ in range(4000):
        gains = random_values(rng, GAINS, 1.0)
        params = random_values(rng, PARAMS, 1.0)
        images.append(corrupted(rng, python_encode(gains, params)[1]))
    images.append((b"\xff" * si.IMAGE_BYTES, "erased"))
    images.append((bytes(si.IMAGE_BYTES), "zeros"))
    out = host(["D " + image.hex() for image, _ in images])
    seen = {}
    for line, (image, label) in zip(out, images):
        check = si.check_of(image)
        seen[check] = seen.get(check, 0) + 1
        if check == si.IMAGE_OK:
            gains, params = si.decode(image)
            payloads = "%s %s" % (GAINS.pack(gains.to_wire()).hex(),
                                  PARAMS.pack(params.to_wire()).hex())
        else:
            payloads = "%s %s" % (UNTOUCHED_GAINS, UNTOUCHED_PARAMS)
        assert line == "D %d %s %d %s" % (check, payloads, check, payloads), (label, image.hex())
    # every check was reached, many times
    assert set(seen) == {si.IMAGE_OK, si.IMAGE_BLANK, si.IMAGE_BAD_MAGIC, si.IMAGE_BAD_VERSION,
                         si.IMAGE_BAD_CRC, si.IMAGE_OUT_OF_RANGE}
    assert min(seen.values()) > 50, seen


def test_settings_status_is_robot_pys_rule(host):
    cases = [(check, applied) for check in range(6) for applied in (0, 1)]
    out = host(["S %d %d" % case for case in cases])
    for line, (check, applied) in zip(out, cases):
        if check == si.IMAGE_BLANK:
            expected = m.SETTINGS_DEFAULTS
        elif check == si.IMAGE_OK and applied:
            expected = m.SETTINGS_LOADED
        else:
            expected = m.SETTINGS_REJECTED
        assert line == "S %d" % expected, (check, applied)


def slot_state(rng, images):
    """Two slots in a random state: each blank, valid, torn by a cut SAVE,
    unsealed, or damaged, with any generation byte."""
    storage = si.blank_eeprom()
    for slot in (0, 1):
        what = rng.randrange(6)
        image = bytearray(rng.choice(images))
        if what == 0:
            continue
        if what == 2:      # a SAVE cut short: a prefix of another image over this one
            cut = rng.randrange(1, si.IMAGE_BYTES)
            image[1:cut] = rng.choice(images)[1:cut]
        elif what == 3:    # unsealed
            image[0] = si.UNSEALED
        elif what == 4:
            image[rng.randrange(si.IMAGE_BYTES)] ^= 1 << rng.randrange(8)
        number = rng.choice((0, 1, 2, 127, 128, 129, 254, 255, rng.randrange(256)))
        si.write_slot(storage, slot, bytes(image), number if rng.random() < 0.9 else None)
    if rng.random() < 0.3:  # generations one apart, as SAVEs leave them
        base = rng.randrange(256)
        storage[si.SLOT_ADDRESSES[0] + si.GENERATION_OFFSET] = base ^ si.GENERATION_XOR
        storage[si.SLOT_ADDRESSES[1] + si.GENERATION_OFFSET] = ((base + rng.choice((1, -1)))
                                                                 & 0xFF) ^ si.GENERATION_XOR
    return storage


def test_the_two_slots_rule_and_save_give_pythons_bytes(host):
    rng = random.Random(18)
    images = [python_encode(random_values(rng, GAINS, 1.0), random_values(rng, PARAMS, 1.0))[1]
              for _ in range(40)]
    start, end = si.SLOT_ADDRESSES[0], si.SLOT_ADDRESSES[1] + si.SLOT_BYTES
    cases = []
    for _ in range(3000):
        storage = slot_state(rng, images)
        if rng.random() < 0.15:    # the image a slot holds already: SAVE writes nothing
            found = si.find(storage)[0]
            new = si.read_slot(storage, found) if found != si.NO_SLOT else rng.choice(images)
        else:
            new = rng.choice(images)
        cases.append((storage, new))
    out = host(["W %s %s %s" % (storage[start:end].hex(), new[si.GAINS_OFFSET:si.PARAMS_OFFSET].hex(),
                                new[si.PARAMS_OFFSET:si.CRC_OFFSET].hex()) for storage, new in cases])
    seen = {}
    for line, (storage, new) in zip(out, cases):
        slot, check = si.find(storage)
        number = si.generation(storage, slot) if slot != si.NO_SLOT else 0
        writes = si.save_writes(storage, new)
        si.save(storage, new)
        assert line == "W %d %d %d 0 %d %s" % (check, slot & 0xFF, number, len(writes),
                                               storage[start:end].hex()), line
        assert si.find(storage)[0] != si.NO_SLOT and si.read_image(storage) == new
        seen[(slot, len(writes))] = seen.get((slot, len(writes)), 0) + 1
    # chosen slot 0, 1 or none; nothing written, or with or without unsealing
    assert set(seen) == {(s, n) for s in (0, 1, si.NO_SLOT) for n in (0, 3, 4)} \
        - {(si.NO_SLOT, 0)}, seen
    assert min(seen.values()) > 30, seen


AVR_PROBE = r"""
#include "settings_store.h"
#include <avr/eeprom.h>
void storage_read(uint16_t address, uint8_t *data, uint8_t n) {
    eeprom_read_block(data, (const void *)address, n);
}
void storage_write(uint16_t address, const uint8_t *data, uint8_t n) {
    eeprom_update_block(data, (void *)address, n);
}
uint8_t gains[alex_uno::SIZE_SET_GAINS], params[alex_uno::SIZE_SET_PARAMS];
int main() {
    uint8_t check = alex_uno::settings_load(gains, params);
    if (check != alex_uno::IMAGE_OK) check = alex_uno::settings_save(gains, params);
    return check;
}
"""


def test_the_store_builds_for_the_atmega328p_without_warnings(tmp_path):
    avr_gxx = require_tool("avr-g++", "apt-get install gcc-avr avr-libc")
    probe = tmp_path / "probe.cpp"
    probe.write_text(AVR_PROBE)
    build = subprocess.run([avr_gxx, "-mmcu=atmega328p", "-std=c++11", "-Os", "-Wall", "-Wextra",
                            "-Werror", "-I", str(SRC), "-o", str(tmp_path / "probe.elf"),
                            str(probe)], capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stderr


def test_avr_replay_is_bit_identical_and_loading_is_cheap(tmp_path):
    """The store on a simulated ATmega328P (avr-g++ + simavr, storage.h over
    avr-libc's EEPROM routines): every outcome and the bytes decoded, encoded
    and stored are settings_image.py's; power-on's load stays under 0.5 ms."""
    for name in ("avr-g++", "avr-size", "simavr"):
        require_tool(name, "apt-get install gcc-avr avr-libc simavr")
    report_path = tmp_path / "avr_settings.json"
    run = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "bench" / "avr_settings.py"),
                          "--json", str(report_path)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    report = json.loads(report_path.read_text())
    assert report["replay_bit_identical"] is True
    for outcome in ("valid", "blank", "magic", "version", "crc", "range"):
        assert report["load_" + outcome]["n"] >= 1, outcome
    assert report["load_valid"]["max"] < 8000          # 16 MHz: 0.5 ms, once per boot
    assert report["store_static_ram_bytes"] == 0
