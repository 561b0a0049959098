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


# -- two slots: a SAVE cut anywhere leaves the old settings or the new -------------
def images():
    return st.builds(image_of, in_range(GAINS), in_range(PARAMS))


@st.composite
def stored(draw):
    """An EEPROM holding a valid image the board boots on (the old settings),
    and what else: an earlier build's single image, or two slots with any
    neighbouring generations (wrap-around included), or a valid slot beside a
    damaged, torn or unsealed one with any generation byte."""
    storage = si.blank_eeprom()
    old = draw(images())
    kind = draw(st.sampled_from(("single", "two", "damaged")))
    if kind == "single":
        si.write_image(storage, old)
        return storage, old
    slot = draw(st.integers(0, 1))
    number = draw(st.integers(0, 255))
    si.write_slot(storage, slot, old, number)
    other = bytearray(draw(images()))
    if kind == "two":
        si.write_slot(storage, 1 - slot, bytes(other), number - 1)
    else:
        how = draw(st.sampled_from(("unsealed", "flip", "torn", "garbage seal")))
        if how == "unsealed":
            other[0] = si.UNSEALED
        elif how == "garbage seal":
            # a whole image whose seal a cut SAVE left as garbage (newer, too)
            other[0] = draw(st.integers(0, 255).filter(lambda v: v != si.MAGIC[0]))
        elif how == "flip":
            other[draw(st.integers(0, si.IMAGE_BYTES - 1))] ^= 1 << draw(st.integers(0, 7))
        else:
            cut = draw(st.integers(1, si.IMAGE_BYTES - 1))
            other[1:cut] = old[1:cut]
            other[0] = si.UNSEALED
        newer = (number + 1) if how == "garbage seal" else draw(st.integers(0, 255))
        si.write_slot(storage, 1 - slot, bytes(other), newer)
    assert si.find(storage)[0] == slot
    return storage, old


def loads(storage):
    gains, params, _, check = si.load(storage)
    return si.encode(gains, params) if check == si.IMAGE_OK else None


@given(stored(), images(), st.data())
@settings(max_examples=600, deadline=None)
def test_a_save_cut_after_any_byte_write_loads_the_old_or_the_new_image(state, new, data):
    """Any prefix of SAVE's byte writes (eeprom_update's: unchanged bytes
    skipped), the byte in flight left as any value, then power-on: the old
    image or the new, and the new once the seal is written."""
    storage, old = state
    writes = si.byte_writes(storage, si.save_writes(storage, new))
    if new == old:
        assert writes == []
    cut = data.draw(st.integers(0, len(writes)), label="byte writes done")
    torn = bytearray(storage)
    for address, value in writes[:cut]:
        torn[address] = value
    if cut < len(writes) and data.draw(st.booleans(), label="a byte in flight"):
        torn[writes[cut][0]] = data.draw(st.one_of(
            st.sampled_from((si.MAGIC[0], si.UNSEALED, 0, writes[cut][1])), st.integers(0, 255)),
            label="its value")
    assert loads(torn) in (old, new)
    if cut == len(writes):
        assert loads(torn) == new
        whole = bytearray(storage)
        si.save(whole, new)
        assert whole == torn and si.save_writes(whole, new) == []   # again: nothing written
    elif cut < len(writes) - 1 or torn[writes[-1][0]] != si.MAGIC[0]:
        assert loads(torn) == old    # unsealed until the seal's write


def test_the_single_image_written_in_place_would_lose_both():
    """The control: the scheme before the two slots (one image rewritten in
    place) has prefixes that load neither image."""
    storage = si.blank_eeprom()
    si.write_image(storage, DEFAULT_IMAGE)
    new = image_of(tuple(v + 1 for v in config.DEFAULT_GAINS.to_wire()),
                   config.DEFAULT_PARAMS.to_wire())
    in_place = si.byte_writes(storage, [(si.IMAGE_ADDRESS, new)])
    neither = 0
    for cut in range(len(in_place)):
        torn = bytearray(storage)
        for address, value in in_place[:cut]:
            torn[address] = value
        neither += loads(torn) not in (DEFAULT_IMAGE, new)
    assert neither >= len(in_place) - 2


def test_a_seal_left_as_garbage_is_never_rewritten_before_the_last_write():
    """Two cut SAVEs: the first left a whole newer image in slot 1 with its
    seal as garbage (0x13), so the board boots on slot 0. The next SAVE goes
    to slot 1 again; were its first write the unsealing one, a power loss in
    it could leave 0x41 there and seal the older cut SAVE's image (neither
    the old settings nor the new). The rule leaves that byte to the last write."""
    storage = si.blank_eeprom()
    si.write_slot(storage, 0, DEFAULT_IMAGE, 7)
    gains = list(config.DEFAULT_GAINS.to_wire())
    gains[0] += 2 << 16
    cut_save = bytearray(image_of(tuple(gains), config.DEFAULT_PARAMS.to_wire()))
    cut_save[0] = 0x13
    si.write_slot(storage, 1, bytes(cut_save), 8)
    assert si.find(storage) == (0, si.IMAGE_OK)
    new = image_of(tuple(v + 1 for v in config.DEFAULT_GAINS.to_wire()),
                   config.DEFAULT_PARAMS.to_wire())
    writes = si.save_writes(storage, new)
    seal = si.SLOT_ADDRESSES[1]
    assert [address for address, _ in writes].count(seal) == 1 and writes[-1][0] == seal
    for address, value in si.byte_writes(storage, writes)[:-1]:
        for in_flight in (value, si.MAGIC[0]):      # each write cut, its byte any value
            torn = bytearray(storage)
            for a, v in si.byte_writes(storage, writes):
                if a == address:
                    torn[a] = in_flight
                    break
                torn[a] = v
            assert loads(torn) == DEFAULT_IMAGE
    # the control: unsealing it first, cut with 0x41 in flight, loads the cut SAVE's
    torn = bytearray(storage)
    torn[seal] = si.MAGIC[0]
    assert loads(torn) == bytes([si.MAGIC[0]]) + bytes(cut_save[1:])


def test_the_slots_generation_rule_wraps_around():
    assert si.newer(1, 0) and si.newer(0, 255) and si.newer(127, 0)
    assert not si.newer(0, 0) and not si.newer(0, 1) and not si.newer(128, 0)
    storage = si.blank_eeprom()
    si.write_slot(storage, 0, DEFAULT_IMAGE, 255)
    other = image_of(tuple(v + 1 for v in config.DEFAULT_GAINS.to_wire()),
                     config.DEFAULT_PARAMS.to_wire())
    si.write_slot(storage, 1, other, 0)
    assert si.find(storage) == (1, si.IMAGE_OK)
    writes = si.save_writes(storage, DEFAULT_IMAGE[:-1] + b"\x00")  # any new image
    assert writes[0] == (si.SLOT_ADDRESSES[0], bytes([si.UNSEALED])) and writes[2] == (
        si.SLOT_ADDRESSES[0] + si.GENERATION_OFFSET, bytes([1 ^ si.GENERATION_XOR]))
    assert si.SLOT_ADDRESSES == (si.IMAGE_ADDRESS, si.IMAGE_ADDRESS + si.SLOT_BYTES)
    assert si.SLOT_ADDRESSES[1] + si.SLOT_BYTES <= si.EEPROM_BYTES


# -- docs/protocol.md states this layout --------------------------------------------
def test_the_doc_states_the_layout_the_address_and_the_version():
    section = DOC.split("### SAVE and the settings image", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| (\d+) \| (\d+) \| (.+?) \|$", section, re.M)
    assert [(int(o), int(n)) for o, n, _ in rows] == [
        (0, 2), (2, 2), (si.GAINS_OFFSET, GAINS.size), (si.PARAMS_OFFSET, PARAMS.size),
        (si.CRC_OFFSET, si.CRC_BYTES)]
    assert "`%s`" % si.MAGIC.hex(" ") in rows[0][2]
    assert "bytes 0..%d" % (si.CRC_OFFSET - 1) in rows[4][2]
    flat = " ".join(section.split())
    assert "an image of %d bytes in one of two slots" % si.IMAGE_BYTES in flat
    assert "slot 0 at EEPROM address 0x%04X" % si.IMAGE_ADDRESS in flat
    assert "Each slot is %d bytes" % si.SLOT_BYTES in flat
    assert "Slot 0 is at 0x%04X, slot 1 at 0x%04X" % si.SLOT_ADDRESSES in flat
    assert "(2) bytes 1..%d of the image" % (si.IMAGE_BYTES - 1) in flat
    assert si.GENERATION_XOR == 0xFF and si.UNSEALED == 0xFF and si.NEWER_SPAN == 0x80
    assert "set to 0xFF" in flat and "is 1..127" in flat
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
