"""Consistent Overhead Byte Stuffing (Cheshire & Baker, 1999), reference form.

A COBS block is a code byte n (1..255) followed by n-1 non-zero data bytes;
a block with n < 255 stands for its data followed by one 0x00, except the
last block of the buffer, whose implied zero is dropped. The output never
contains 0x00, so 0x00 can delimit frames. Output length for k input bytes:
k + 1 when k < 254. These whole-buffer helpers are the reference; frame.py
does the same work in place and streaming.
"""


class CobsError(ValueError):
    pass


def encoded_length(raw_length):
    """Worst-case COBS length for raw_length bytes."""
    return raw_length + 1 + raw_length // 254


def cobs_encode_into(out, out_start, data, start=0, end=None):
    """Encodes data[start:end] into out[out_start:]; returns the end index.
    Byte-identical to the reference encoder (no trailing block after a final
    full 254-byte run)."""
    if end is None:
        end = len(data)
    code_at = out_start
    write = out_start + 1
    code = 1
    for i in range(start, end):
        byte = data[i]
        if byte:
            out[write] = byte
            write += 1
            code += 1
        if not byte or code == 0xFF:
            out[code_at] = code
            code = 1
            code_at = write
            if not byte or i + 1 < end:
                write += 1
    if code_at < write:
        out[code_at] = code
    return write


def cobs_encode(data):
    out = bytearray(encoded_length(len(data)))
    n = cobs_encode_into(out, 0, data)
    return bytes(out[:n])


def cobs_decode_into(out, data, start=0, end=None):
    """Decodes data[start:end] into out; returns the decoded length, or -1 if
    the input is not valid COBS (a zero byte, or a block running past the end).
    Decoding in place (out is data, out position <= read position) is allowed."""
    if end is None:
        end = len(data)
    read = start
    write = 0
    while read < end:
        code = data[read]
        if code == 0:
            return -1
        read += 1
        block_end = read + code - 1
        if block_end > end:
            return -1
        while read < block_end:
            byte = data[read]
            if byte == 0:
                return -1
            out[write] = byte
            write += 1
            read += 1
        if code != 0xFF and read < end:
            out[write] = 0
            write += 1
    return write


def cobs_decode(data):
    out = bytearray(len(data))
    n = cobs_decode_into(out, data)
    if n < 0:
        raise CobsError("invalid COBS data")
    return bytes(out[:n])
