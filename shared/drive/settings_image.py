"""The settings image: the gains and parameters as the robot keeps them in its
EEPROM across resets. SAVE writes it; power-on loads it if every check passes,
else the robot boots on its defaults (docs/protocol.md, "SAVE and the settings
image").

At EEPROM address IMAGE_ADDRESS, little-endian, IMAGE_BYTES in all:

    offset  bytes  field
    0       2      magic, MAGIC ("AL")
    2       2      layout version, u16: LAYOUT_VERSION
    4       45     the SET_GAINS payload, exactly as on the wire
    49      13     the SET_PARAMS payload, exactly as on the wire
    62      2      CRC-16/IBM-SDLC (shared/protocol/crc16.py) of bytes 0..61, u16

The payloads are messages.py's own layouts, so the image follows the wire by
construction. LAYOUT_VERSION is the CRC-16 of the two payloads' field names
and struct codes: it changes by itself whenever a field is added, removed,
renamed, reordered or retyped, so a board never reads an image written under
another layout as if it were this one. A change of a field's range alone keeps
the layout; an image whose values the new ranges refuse is rejected by the
range check instead.

Two slots hold an image each, so that a SAVE cut short by a reset or a power
loss leaves the settings of before it or the new ones, never neither (the
rule, the write order and why it holds: "Two slots" below, and the docs).

decode() checks in this order and names the first check that fails:
blank (every byte 0xFF, an erased EEPROM: nothing was ever saved), magic,
version, CRC, then each field's wire range. The firmware's port
(firmware_arduino/alex/src/settings_store.h) makes the same checks in the same
order; its layout constants are generated from this file
(tools/gen_firmware_settings.py).
"""
import struct

from shared.drive import config
from shared.errors import AlexError
from shared.protocol import messages as m
from shared.protocol.crc16 import crc16

EEPROM_BYTES = 1024   # the ATmega328P's EEPROM
ERASED_BYTE = 0xFF    # what an erased EEPROM cell reads
# Not address 0: the first cells are the ones a brown-out during a write most
# often corrupts on the AVR, and sketches commonly use them.
IMAGE_ADDRESS = 0x0040
MAGIC = b"AL"

_GAINS = m.BY_NAME["SET_GAINS"]
_PARAMS = m.BY_NAME["SET_PARAMS"]
HEADER_BYTES = 4
GAINS_OFFSET = HEADER_BYTES
PARAMS_OFFSET = GAINS_OFFSET + _GAINS.size
CRC_OFFSET = PARAMS_OFFSET + _PARAMS.size
CRC_BYTES = 2
IMAGE_BYTES = CRC_OFFSET + CRC_BYTES


def layout_text():
    """The layout the version stands for: each payload's field names and codes."""
    parts = []
    for spec in (_GAINS, _PARAMS):
        parts.append(spec.name + ":" + ",".join(
            field[m.FIELD_NAME] + "=" + field[m.FIELD_FORMAT] for field in spec.fields))
    return ";".join(parts)


LAYOUT_VERSION = crc16(layout_text().encode())

# The checks, in the order decode() makes them; the firmware returns the same
# numbers (settings_store.h).
IMAGE_OK = 0
IMAGE_BLANK = 1
IMAGE_BAD_MAGIC = 2
IMAGE_BAD_VERSION = 3
IMAGE_BAD_CRC = 4
IMAGE_OUT_OF_RANGE = 5
IMAGE_BAD_SIZE = 6    # Python only: the firmware's images have a fixed size
CHECK_NAMES = {
    IMAGE_OK: "every check passed",
    IMAGE_BLANK: "blank (erased: nothing saved)",
    IMAGE_BAD_MAGIC: "bad magic",
    IMAGE_BAD_VERSION: "another layout version",
    IMAGE_BAD_CRC: "bad CRC",
    IMAGE_OUT_OF_RANGE: "a field outside its wire range",
    IMAGE_BAD_SIZE: "wrong size",
}


class SettingsImageError(AlexError):
    """A settings image that decode() refuses; .check says which check failed
    (one of the IMAGE_* numbers above)."""

    def __init__(self, check, detail=""):
        text = CHECK_NAMES[check]
        super().__init__("settings image refused: " + text + (": " + detail if detail else ""))
        self.check = check


def encode(gains, params):
    """The image of config.Gains and config.DriveParams, IMAGE_BYTES bytes.
    Values outside their wire ranges raise SettingsImageError: a robot only
    holds values it accepted, so such an image could never be loaded."""
    gains_values = gains.to_wire()
    params_values = params.to_wire()
    _check_ranges(gains_values, params_values)
    image = bytearray(IMAGE_BYTES)
    image[0:2] = MAGIC
    struct.pack_into("<H", image, 2, LAYOUT_VERSION)
    struct.pack_into(_GAINS.layout, image, GAINS_OFFSET, *gains_values)
    struct.pack_into(_PARAMS.layout, image, PARAMS_OFFSET, *params_values)
    struct.pack_into("<H", image, CRC_OFFSET, crc16(image, 0, CRC_OFFSET))
    return bytes(image)


def decode(image):
    """(config.Gains, config.DriveParams) from an image, or SettingsImageError
    naming the first check that failed."""
    if len(image) != IMAGE_BYTES:
        raise SettingsImageError(IMAGE_BAD_SIZE, "%d bytes, not %d" % (len(image), IMAGE_BYTES))
    blank = True
    for byte in image:
        if byte != ERASED_BYTE:
            blank = False
            break
    if blank:
        raise SettingsImageError(IMAGE_BLANK)
    if bytes(image[0:2]) != MAGIC:
        raise SettingsImageError(IMAGE_BAD_MAGIC)
    version = struct.unpack_from("<H", image, 2)[0]
    if version != LAYOUT_VERSION:
        raise SettingsImageError(IMAGE_BAD_VERSION, "0x%04X, this build's is 0x%04X"
                                 % (version, LAYOUT_VERSION))
    if struct.unpack_from("<H", image, CRC_OFFSET)[0] != crc16(image, 0, CRC_OFFSET):
        raise SettingsImageError(IMAGE_BAD_CRC)
    gains_values = struct.unpack_from(_GAINS.layout, image, GAINS_OFFSET)
    params_values = struct.unpack_from(_PARAMS.layout, image, PARAMS_OFFSET)
    _check_ranges(gains_values, params_values)
    return config.Gains.from_wire(gains_values), config.DriveParams.from_wire(params_values)


def check_of(image):
    """IMAGE_OK, or the number of the first check decode() fails."""
    try:
        decode(image)
    except SettingsImageError as error:
        return error.check
    return IMAGE_OK


def _check_ranges(gains_values, params_values):
    for spec, values in ((_GAINS, gains_values), (_PARAMS, params_values)):
        index = spec.out_of_range(values)
        if index >= 0:
            field = spec.fields[index]
            raise SettingsImageError(IMAGE_OUT_OF_RANGE, "%s.%s = %d, not in %d..%d" % (
                spec.name, field[m.FIELD_NAME], values[index], field[m.FIELD_MIN],
                field[m.FIELD_MAX]))


def blank_eeprom():
    """An erased EEPROM, as a board leaves the factory."""
    return bytearray(bytes([ERASED_BYTE]) * EEPROM_BYTES)


# -- Two slots ---------------------------------------------------------------
# Each slot is an image (IMAGE_BYTES, as above) and one generation byte after
# it, SLOT_BYTES in all. Slot 0 is at IMAGE_ADDRESS, where builds before the
# two slots kept their single image; slot 1 follows it. The generation byte
# holds the generation's complement (GENERATION_XOR), so an erased cell reads
# as generation 0: a board's old single image loads as slot 0, generation 0.
#
# Load (find()): the slot whose generation is the newer (newer(), modulo 256)
# is checked first, the other one only if the first fails decode()'s checks;
# the first that passes is loaded. Equal generations: slot 0 first. When both
# fail, the check reported is the first slot's, or the second's if the first
# is blank (so IMAGE_BLANK means both are). This is the rule "the valid slot
# with the newer generation": a slot that fails is never chosen, whatever its
# generation byte says.
#
# SAVE (save_writes()): the new image goes to the slot find() does not choose
# (slot 0 if it chose none), with the chosen one's generation + 1 (0 if none),
# in this order: (1) if the target's first magic byte (SEAL_OFFSET) holds
# MAGIC[0], it is set to UNSEALED, so the slot fails its magic check from here
# on, whatever the rest holds (any other value fails it already, and is left
# alone); (2) every other byte of the image, then the generation byte; (3) the
# first magic byte itself, the seal, last. A reset anywhere before (3) ends
# leaves the target unsealed, or, if (1) was the byte in flight, sealed over
# its own earlier bytes: a slot that was sealed before and lost to the chosen
# one, so it loses again. Either way the chosen slot is untouched and wins:
# the board boots on the settings of before. After (3) the target holds the
# whole new image and the newer generation: it boots on the new ones. (Why (1)
# leaves a byte that is not MAGIC[0]: a slot can hold a whole newer image
# whose seal a cut SAVE left as garbage; rewriting that byte could seal it.)
# A SAVE whose image equals the chosen slot's writes nothing at all.
# The generation byte is not under the CRC: it is only ever written while its
# slot is unsealed, so a torn SAVE cannot leave a sealed slot with a partial
# one (a cell that decays later makes the board load the older image).
SLOT_COUNT = 2
GENERATION_OFFSET = IMAGE_BYTES
SLOT_BYTES = IMAGE_BYTES + 1
SLOT_ADDRESSES = (IMAGE_ADDRESS, IMAGE_ADDRESS + SLOT_BYTES)
GENERATION_XOR = 0xFF
SEAL_OFFSET = 0          # the first magic byte
UNSEALED = ERASED_BYTE   # never MAGIC[0]; erased cells need no write
NO_SLOT = -1
NEWER_SPAN = 0x80        # a generation newer by 1..NEWER_SPAN - 1 (modulo 256)


def slot_address(slot):
    return SLOT_ADDRESSES[slot]


def read_slot(storage, slot):
    """The image in a slot (IMAGE_BYTES, without the generation byte)."""
    start = SLOT_ADDRESSES[slot]
    return bytes(storage[start:start + IMAGE_BYTES])


def generation(storage, slot):
    """A slot's generation, 0..255 (whatever the slot holds)."""
    return storage[SLOT_ADDRESSES[slot] + GENERATION_OFFSET] ^ GENERATION_XOR


def newer(a, b):
    """Whether generation a is newer than b, modulo 256: a follows b by 1..127."""
    return 0 < ((a - b) & 0xFF) < NEWER_SPAN


def find(storage):
    """(slot, check): the slot that power-on loads and IMAGE_OK, or (NO_SLOT,
    the check that failed) when neither slot passes (the rule above)."""
    first = 1 if newer(generation(storage, 1), generation(storage, 0)) else 0
    first_check = check_of(read_slot(storage, first))
    if first_check == IMAGE_OK:
        return first, IMAGE_OK
    second_check = check_of(read_slot(storage, 1 - first))
    if second_check == IMAGE_OK:
        return 1 - first, IMAGE_OK
    return NO_SLOT, (second_check if first_check == IMAGE_BLANK else first_check)


def load(storage):
    """(gains, params, slot, check) of what power-on loads: the payloads of
    find()'s slot, or (None, None, NO_SLOT, check)."""
    slot, check = find(storage)
    if slot == NO_SLOT:
        return None, None, NO_SLOT, check
    gains, params = decode(read_slot(storage, slot))
    return gains, params, slot, check


def read_image(storage):
    """The image power-on loads, or slot 0's when neither slot passes."""
    slot = find(storage)[0]
    return read_slot(storage, 0 if slot == NO_SLOT else slot)


def save_writes(storage, image):
    """The writes a SAVE of image makes, in order: a list of (address,
    bytes), empty when the slot power-on would load already holds image."""
    slot = find(storage)[0]
    if slot != NO_SLOT and read_slot(storage, slot) == bytes(image):
        return []
    if slot == NO_SLOT:
        target, number = 0, 0
    else:
        target, number = 1 - slot, (generation(storage, slot) + 1) & 0xFF
    start = SLOT_ADDRESSES[target]
    writes = []
    if storage[start + SEAL_OFFSET] == MAGIC[SEAL_OFFSET]:   # else unsealed already
        writes.append((start + SEAL_OFFSET, bytes([UNSEALED])))
    return writes + [(start + SEAL_OFFSET + 1, bytes(image[SEAL_OFFSET + 1:])),
                     (start + GENERATION_OFFSET, bytes([number ^ GENERATION_XOR])),
                     (start + SEAL_OFFSET, bytes(image[SEAL_OFFSET:SEAL_OFFSET + 1]))]


def byte_writes(storage, writes):
    """The writes as the EEPROM makes them, one changed byte at a time: a list
    of (address, value) that skips a byte already holding its value, as
    eeprom_update_byte does (the firmware's storage_write)."""
    shadow = bytearray(storage)
    out = []
    for address, data in writes:
        for i in range(len(data)):
            if shadow[address + i] != data[i]:
                shadow[address + i] = data[i]
                out.append((address + i, data[i]))
    return out


def save(storage, image):
    """SAVE's writes of image into storage; returns them (save_writes())."""
    writes = save_writes(storage, image)
    for address, data in writes:
        storage[address:address + len(data)] = data
    return writes


def write_slot(storage, slot, image, number=None):
    """Puts image into a slot as it is, and the generation number if given
    (tests, and boards of earlier builds: write_image)."""
    start = SLOT_ADDRESSES[slot]
    storage[start:start + IMAGE_BYTES] = image
    if number is not None:
        storage[start + GENERATION_OFFSET] = (number & 0xFF) ^ GENERATION_XOR


def write_image(storage, image):
    """The single image of builds before the two slots: at IMAGE_ADDRESS
    (slot 0), the generation byte left as it is (erased: generation 0)."""
    write_slot(storage, 0, image)
