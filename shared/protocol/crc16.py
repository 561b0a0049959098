"""CRC-16/IBM-SDLC, the HDLC frame check sequence (also called CRC-16/X-25).

Catalogue parameters: width 16, poly 0x1021, init 0xFFFF, refin true,
refout true, xorout 0xFFFF; check("123456789") == 0x906E.

Why a reflected CRC: a UART sends each byte least significant bit first, so
a noise burst on the wire is contiguous in LSB-first bit order. A reflected
CRC treats the data in exactly that order, which makes its guarantee (every
burst of <= 16 bits detected) hold for bursts on the real line. It is also the
CRC that avr-libc ships as _crc_ccitt_update(), so the firmware gets it for free.
"""
from array import array

POLY_REFLECTED = 0x8408  # 0x1021 bit-reversed
INIT = 0xFFFF
XOR_OUT = 0xFFFF
CHECK = 0x906E


def _make_table():
    table = array("H", [0] * 256)
    for index in range(256):
        crc = index
        for _ in range(8):
            if crc & 1:
                crc = (crc >> 1) ^ POLY_REFLECTED
            else:
                crc >>= 1
        table[index] = crc
    return table


TABLE = _make_table()


def crc16_update(register, data, start=0, end=None):
    """Folds data[start:end] into a raw register (no final xor)."""
    if end is None:
        end = len(data)
    table = TABLE
    for i in range(start, end):
        register = (register >> 8) ^ table[(register ^ data[i]) & 0xFF]
    return register


def crc16(data, start=0, end=None):
    """The CRC-16/IBM-SDLC of data[start:end]."""
    return crc16_update(INIT, data, start, end) ^ XOR_OUT
