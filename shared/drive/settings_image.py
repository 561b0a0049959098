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


def read_image(storage):
    return storage[IMAGE_ADDRESS:IMAGE_ADDRESS + IMAGE_BYTES]


def write_image(storage, image):
    storage[IMAGE_ADDRESS:IMAGE_ADDRESS + IMAGE_BYTES] = image
