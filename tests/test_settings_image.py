"""shared/drive/settings_image.py: the EEPROM image SAVE writes and power-on
reads. Its layout follows the wire, every check names itself and fires in the
documented order, and docs/protocol.md states the same layout."""
import re
import struct

import pytest
from hypothesis import given, settings, strategies as st

from conftest import REPO_ROOT, run_micropython
from shared.drive import config
from shared.drive import settings_image as si
from shared.errors import AlexError
from shared.protocol import messages as m
from shared.protocol.crc16 import crc16

GAINS = m.BY_NAME["SET_GAINS"]
PARAMS = m.BY_NAME["SET_PARAMS"]
DOC = (REPO_ROOT / "docs" / "protocol.md").read_text()


def in_range(spec):
    return st.tuples(*[st.integers(f[m.FIELD_MIN], f[m.FIELD_MAX]) for f in spec.fields])


def image_of(gains_values, params_values):
    return si.encode(config.Gains.from_wire(gains_values),
                     config.DriveParams.from_wire(params_values))


def resealed(image):
    """The image with its CRC recomputed: a change the CRC cannot see."""
    image = bytearray(image)
    struct.pack_into("<H", image, si.CRC_OFFSET, crc16(image, 0, si.CRC_OFFSET))
    return bytes(image)


def check(image):
    with pytest.raises(si.SettingsImageError) as caught:
        si.decode(image)
    return caught.value.check


DEFAULT_IMAGE = si.encode(config.DEFAULT_GAINS, config.DEFAULT_PARAMS)


@given(in_range(GAINS), in_range(PARAMS))
@settings(max_examples=300, deadline=None)
def test_the_image_is_magic_version_the_two_wire_payloads_and_their_crc(gains, params):
    image = image_of(gains, params)
    assert len(image) == si.IMAGE_BYTES == 4 + GAINS.size + PARAMS.size + 2
    assert image[0:2] == b"AL"
    assert struct.unpack_from("<H", image, 2)[0] == si.LAYOUT_VERSION
    assert image[si.GAINS_OFFSET:si.PARAMS_OFFSET] == GAINS.pack(gains)   # exactly the wire's
    assert image[si.PARAMS_OFFSET:si.CRC_OFFSET] == PARAMS.pack(params)
    assert struct.unpack_from("<H", image, si.CRC_OFFSET)[0] == crc16(image[:si.CRC_OFFSET])
    decoded_gains, decoded_params = si.decode(image)
    assert decoded_gains.to_wire() == gains and decoded_params.to_wire() == params
    assert si.check_of(image) == si.IMAGE_OK


def test_an_erased_eeprom_is_blank_not_corrupt():
    eeprom = si.blank_eeprom()
    assert len(eeprom) == si.EEPROM_BYTES == 1024 and set(eeprom) == {0xFF}
    assert check(si.read_image(eeprom)) == si.IMAGE_BLANK
    # One byte written is no longer blank: it is a corrupt image.
    partly = bytearray(b"\xff" * si.IMAGE_BYTES)
    partly[si.CRC_OFFSET + 1] = 0xFE
    assert check(bytes(partly)) == si.IMAGE_BAD_MAGIC
    all_zero = bytes(si.IMAGE_BYTES)
    assert check(all_zero) == si.IMAGE_BAD_MAGIC


def test_each_check_names_itself():
    image = bytearray(DEFAULT_IMAGE)
    image[1] ^= 0x01
    assert check(resealed(image)) == si.IMAGE_BAD_MAGIC
    image = bytearray(DEFAULT_IMAGE)
    struct.pack_into("<H", image, 2, si.LAYOUT_VERSION ^ 0x0100)
    with pytest.raises(si.SettingsImageError, match="another layout version: 0x"):
        si.decode(resealed(image))
    image = bytearray(DEFAULT_IMAGE)
    image[si.GAINS_OFFSET] ^= 0x10
    with pytest.raises(si.SettingsImageError, match="bad CRC"):
        si.decode(bytes(image))
    bad_deadband = list(config.DEFAULT_PARAMS.to_wire())
    bad_deadband[4] = 255  # the wire takes 0..254
    image = bytearray(DEFAULT_IMAGE)
    image[si.PARAMS_OFFSET:si.CRC_OFFSET] = struct.pack(PARAMS.layout, *bad_deadband)
    with pytest.raises(si.SettingsImageError,
                       match=r"outside its wire range: SET_PARAMS.pwm_deadband = 255, not in 0..254"):
        si.decode(resealed(image))
    with pytest.raises(si.SettingsImageError, match="wrong size: 63 bytes, not 64"):
        si.decode(DEFAULT_IMAGE[:-1])
    assert isinstance(si.SettingsImageError(si.IMAGE_BAD_CRC), AlexError)  # one line, exit 2


def test_the_checks_run_in_the_documented_order():
    """blank, magic, version, CRC, range: with several faults the first is named."""
    bad_fuzzy = list(config.DEFAULT_GAINS.to_wire())
    bad_fuzzy[6] = 2
    image = bytearray(DEFAULT_IMAGE)
    image[si.GAINS_OFFSET:si.PARAMS_OFFSET] = struct.pack(GAINS.layout, *bad_fuzzy)
    assert check(resealed(image)) == si.IMAGE_OUT_OF_RANGE
    assert check(bytes(image)) == si.IMAGE_BAD_CRC            # range fault + CRC fault
    struct.pack_into("<H", image, 2, 7)
    assert check(bytes(image)) == si.IMAGE_BAD_VERSION        # + version fault
    image[0] = 0
    assert check(bytes(image)) == si.IMAGE_BAD_MAGIC          # + magic fault


@given(st.integers(si.HEADER_BYTES * 8, si.IMAGE_BYTES * 8 - 1))
@settings(max_examples=200, deadline=None)
def test_every_single_bit_flip_after_the_header_is_a_bad_crc(bit):
    image = bytearray(DEFAULT_IMAGE)
    image[bit // 8] ^= 1 << (bit % 8)
    assert check(bytes(image)) == si.IMAGE_BAD_CRC


def test_out_of_range_values_are_refused_by_encode_too():
    gains = config.DEFAULT_GAINS.copy()
    gains.kp_f_q16 = -1
    with pytest.raises(si.SettingsImageError, match="SET_GAINS.kp_f_q16 = -1"):
        si.encode(gains, config.DEFAULT_PARAMS)


def test_the_layout_version_stands_for_every_field_name_and_code_in_order():
    text = si.layout_text()
    assert si.LAYOUT_VERSION == crc16(text.encode())
    parsed = []
    for part in text.split(";"):
        name, fields = part.split(":")
        parsed.append((name, [tuple(f.split("=")) for f in fields.split(",")]))
    assert parsed == [(spec.name, [(f[0], f[1]) for f in spec.fields]) for spec in (GAINS, PARAMS)]
    assert si.LAYOUT_VERSION != 0xFFFF  # never the erased value


def test_the_image_fits_the_eeprom_away_from_address_0():
    assert 0 < si.IMAGE_ADDRESS and si.IMAGE_ADDRESS + si.IMAGE_BYTES <= si.EEPROM_BYTES
    eeprom = si.blank_eeprom()
    si.write_image(eeprom, DEFAULT_IMAGE)
    assert len(eeprom) == si.EEPROM_BYTES
    assert si.read_image(eeprom) == DEFAULT_IMAGE
    outside = eeprom[:si.IMAGE_ADDRESS] + eeprom[si.IMAGE_ADDRESS + si.IMAGE_BYTES:]
    assert set(outside) == {0xFF}


# -- docs/protocol.md states this layout --------------------------------------------
def test_the_doc_states_the_layout_the_address_and_the_version():
    section = DOC.split("### SAVE and the settings image", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| (\d+) \| (\d+) \| (.+?) \|$", section, re.M)
    assert [(int(o), int(n)) for o, n, _ in rows] == [
        (0, 2), (2, 2), (si.GAINS_OFFSET, GAINS.size), (si.PARAMS_OFFSET, PARAMS.size),
        (si.CRC_OFFSET, si.CRC_BYTES)]
    assert "`%s`" % si.MAGIC.hex(" ") in rows[0][2]
    assert "bytes 0..%d" % (si.CRC_OFFSET - 1) in rows[4][2]
    assert "one image of %d bytes at EEPROM address 0x%04X" % (si.IMAGE_BYTES, si.IMAGE_ADDRESS) \
        in " ".join(section.split())
    assert "it is\n0x%04X." % si.LAYOUT_VERSION in section
    text = si.layout_text()
    shown = re.search(r"^`(SET_GAINS:.*)`$", section, re.M).group(1)
    head, tail = shown.split(",...,", 1)[0], shown.rsplit(",...,", 1)[1]
    assert text.startswith(head) and text.endswith(tail)
    order = re.findall(r"^\| (\w+(?: \w+)?) \| .* \| (\d), ", section, re.M)
    assert [name for name, _ in order] == ["blank", "magic", "version", "CRC", "range",
                                           "integer path"]


def test_the_doc_shows_the_image_of_the_defaults():
    line = re.search(r"^image: (.*)$", DOC, re.M).group(1)
    assert bytes.fromhex(line) == DEFAULT_IMAGE, "run python tools/doc_defaults_table.py"


# -- MicroPython ------------------------------------------------------------------
MICRO = r"""
from shared.drive import settings_image as si
from shared.drive import config
image = si.encode(config.DEFAULT_GAINS, config.DEFAULT_PARAMS)
g, p = si.decode(image)
bad = bytearray(image)
bad[20] ^= 4
try:
    si.decode(bytes(bad))
    code = 0
except si.SettingsImageError as e:
    code = e.check
print("image", image.hex(), g.to_wire() == config.DEFAULT_GAINS.to_wire(), code,
      si.check_of(si.read_image(si.blank_eeprom())))
"""


def test_micropython_encodes_and_decodes_the_same_bytes(micropython):
    result = run_micropython(micropython, MICRO)
    assert result.returncode == 0, result.stdout + result.stderr
    assert result.stdout.split() == ["image", DEFAULT_IMAGE.hex(), "True",
                                     str(si.IMAGE_BAD_CRC), str(si.IMAGE_BLANK)]
