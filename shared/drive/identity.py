"""The robot's identity in its EEPROM: who answers a host that reconnects.

Two numbers behind a CRC, at IDENTITY_ADDRESS (apart from the settings
image, docs/protocol.md "SAVE and the settings image"):
  * robot_id, 32 bits, drawn once, at the first HELLO a blank EEPROM sees
    (on the Uno from the timers at that moment: a host's timing is not the
    board's; in the twin from the caller), and kept for the board's life;
  * boot_count, 16 bits, one more at every power-on of a board with an id.
GET_IDENTITY reports them with the uptime and the build id. A host that
reconnects compares them with what it saw before (host/link/handshake.py):
the same id and boot count is the same robot in the same boot; the same id
and another count, the same robot rebooted; another id, another robot.

Layout: robot_id (u32 LE), boot_count (u16 LE), CRC-16 of those six bytes
(u16 LE). An erased or torn record fails its CRC and reads as no identity.
"""
import struct

from shared.protocol.crc16 import crc16

IDENTITY_ADDRESS = 0x0010
IDENTITY_BYTES = 8
_LAYOUT = "<IH"
NO_ROBOT_ID = 0           # what GET_IDENTITY reports before the first HELLO drew one


def read(storage):
    """(robot_id, boot_count) of a valid record, else None."""
    record = bytes(storage[IDENTITY_ADDRESS:IDENTITY_ADDRESS + IDENTITY_BYTES])
    if len(record) != IDENTITY_BYTES:
        return None
    (check,) = struct.unpack_from("<H", record, 6)
    if crc16(record, 0, 6) != check:
        return None
    robot_id, boot_count = struct.unpack_from(_LAYOUT, record, 0)
    if robot_id == NO_ROBOT_ID:
        return None
    return robot_id, boot_count


def encode(robot_id, boot_count):
    body = struct.pack(_LAYOUT, robot_id & 0xFFFFFFFF, boot_count & 0xFFFF)
    return body + struct.pack("<H", crc16(body))


def write(storage, robot_id, boot_count):
    storage[IDENTITY_ADDRESS:IDENTITY_ADDRESS + IDENTITY_BYTES] = encode(robot_id, boot_count)


def power_on(storage):
    """At every power-on: the stored identity with its boot count one more
    (written back), or (NO_ROBOT_ID, 0) for a board without one (nothing
    written: the first HELLO draws the id)."""
    stored = read(storage)
    if stored is None:
        return NO_ROBOT_ID, 0
    robot_id, boot_count = stored
    boot_count = (boot_count + 1) & 0xFFFF
    write(storage, robot_id, boot_count)
    return robot_id, boot_count


def new_robot_id(seed):
    """The id a blank board takes at its first HELLO: the seed (on the Uno
    the first HELLO's ms and the timers' counts then; in the twin that ms and
    a number per robot), never NO_ROBOT_ID."""
    return (seed & 0xFFFFFFFF) or 1
