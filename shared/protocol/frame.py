"""Frames on the wire, and the streaming decoder that never loses sync.

    frame   = COBS(header || payload) || trailer || 0x00
    header  = version, kind, seq, msg_id            (4 bytes)
    trailer = the CRC-16/IBM-SDLC of the COBS bytes, 7 bits per byte with the
              top bit set, so it holds no 0x00:
              t0 = 0x80 | crc[6:0], t1 = 0x80 | crc[13:7], t2 = 0x80 | crc[15:14]

Why the CRC covers the COBS bytes rather than the decoded ones: a flipped bit
in a COBS code byte moves the zeros it stands for, which turns one bit error
on the wire into a many-bit error in the decoded frame, beyond what a CRC-16
guarantees to catch. Measured (tools/bench/bench_link_faults.py --classic):
with the textbook COBS(header|payload|CRC) layout, 1,110 of 10^6 frames with
1-3 flipped bits or a <= 16-bit burst got past every check but the CRC with
an error beyond its guarantee (each then slips through with odds 2^-16). Over
the wire bytes, every error of up to 3 bits and every burst of up to 16 bits
is caught for sure (Hamming distance 4 of this CRC at these lengths), and the
trailer's 7-bits-per-byte code keeps that true for the CRC bytes themselves.
"""
from shared.protocol.cobs import cobs_decode_into, cobs_encode_into, encoded_length
from shared.protocol.crc16 import crc16, crc16_update, INIT, XOR_OUT
from shared.protocol.messages import (
    COMMAND, ID_HELLO, ID_VERSION, KIND_OF_ID, MAX_FRAME_BYTES, PAYLOAD_SIZE,
    PROTOCOL_VERSION, TELEMETRY)
from array import array

HEADER_BYTES = 4
TRAILER_BYTES = 3
DELIMITER = 0
# Encoded bytes between delimiters: everything but the delimiter itself.
MAX_ENCODED_BYTES = MAX_FRAME_BYTES - 1
MAX_COBS_BYTES = MAX_ENCODED_BYTES - TRAILER_BYTES
MAX_RAW_BYTES = MAX_COBS_BYTES - 1  # COBS adds one byte below 254
MAX_PAYLOAD_BYTES = MAX_RAW_BYTES - HEADER_BYTES
MIN_ENCODED_BYTES = HEADER_BYTES + 1 + TRAILER_BYTES
FRAME_OVERHEAD_BYTES = HEADER_BYTES + 1 + TRAILER_BYTES + 1

# What the decoder says about each delimited chunk; also the index into
# FrameDecoder.counts.
EMPTY = 0            # two delimiters in a row: not an error, senders may pad with 0x00
FRAME = 1            # a valid frame
REJECT_OVERSIZE = 2  # more than MAX_ENCODED_BYTES before the delimiter
REJECT_SHORT = 3     # too few bytes for header and trailer
REJECT_CRC = 4       # malformed trailer or CRC mismatch
REJECT_COBS = 5      # CRC fine but not valid COBS (a sender bug)
REJECT_VERSION = 6   # another protocol version (HELLO/VERSION excepted)
REJECT_KIND = 7      # kind byte unknown, or wrong for this id
REJECT_UNKNOWN_ID = 8
REJECT_LENGTH = 9    # payload size wrong for this id
RESULT_NAMES = ("empty", "frames", "oversize", "short", "crc", "cobs", "version",
                "kind", "unknown_id", "length")


def trailer_bytes(crc):
    return 0x80 | (crc & 0x7F), 0x80 | ((crc >> 7) & 0x7F), 0x80 | (crc >> 14)


def trailer_value(t0, t1, t2):
    """The CRC a trailer holds, or -1 if it is malformed."""
    if (t0 & t1 & t2 & 0x80) == 0 or (t2 & 0x7C):
        return -1
    return (t0 & 0x7F) | ((t1 & 0x7F) << 7) | ((t2 & 0x03) << 14)


class FrameEncoder:
    """Encodes frames into one preallocated buffer: no allocation per frame."""

    def __init__(self):
        self.raw = bytearray(MAX_RAW_BYTES)
        self.out = bytearray(MAX_FRAME_BYTES + 1)  # + a leading 0x00 (lead=True)
        self.view = memoryview(self.out)
        # One view per length, made once: encode() then allocates nothing.
        self.views = tuple(self.view[:n] for n in range(MAX_FRAME_BYTES + 2))

    def encode(self, kind, seq, msg_id, payload=b"", version=PROTOCOL_VERSION, lead=False):
        """Returns a memoryview of the frame, valid until the next call; with
        lead=True, the frame comes after one 0x00 (which ends whatever partial
        frame the receiver holds)."""
        size = len(payload)
        if size > MAX_PAYLOAD_BYTES:
            raise ValueError("payload of %d bytes exceeds %d" % (size, MAX_PAYLOAD_BYTES))
        raw = self.raw
        raw[0] = version
        raw[1] = kind
        raw[2] = seq & 0xFF
        raw[3] = msg_id
        for i in range(size):
            raw[HEADER_BYTES + i] = payload[i]
        out = self.out
        start = 1 if lead else 0
        out[0] = DELIMITER
        n = cobs_encode_into(out, start, raw, 0, HEADER_BYTES + size)
        crc = crc16(out, start, n)  # the trailer, as trailer_bytes() (inline: no tuple)
        out[n] = 0x80 | (crc & 0x7F)
        out[n + 1] = 0x80 | ((crc >> 7) & 0x7F)
        out[n + 2] = 0x80 | (crc >> 14)
        out[n + 3] = DELIMITER
        return self.views[n + 4]


_ENCODER = FrameEncoder()


def encode_frame(kind, seq, msg_id, payload=b"", version=PROTOCOL_VERSION):
    """One frame as bytes (allocates; convenient on the host)."""
    return bytes(_ENCODER.encode(kind, seq, msg_id, payload, version))


def frame_length(payload_bytes):
    return encoded_length(HEADER_BYTES + payload_bytes) + TRAILER_BYTES + 1


class Frame:
    """A decoded frame (the host's convenience; the decoder itself keeps none)."""
    __slots__ = ("version", "kind", "seq", "msg_id", "payload")

    def __init__(self, version, kind, seq, msg_id, payload):
        self.version = version
        self.kind = kind
        self.seq = seq
        self.msg_id = msg_id
        self.payload = payload

    def __repr__(self):
        return "Frame(kind=%d, seq=%d, id=0x%02X, payload=%r)" % (
            self.kind, self.seq, self.msg_id, self.payload)


class FrameDecoder:
    """A streaming state machine: feed it bytes in any chunks.

    Bytes collect in a preallocated buffer until a delimiter; each delimited
    chunk is then checked in order (size, trailer, CRC, COBS, version, kind,
    id, payload size) and is either a frame or one counted kind of reject.
    Whatever a chunk held, the next byte after its delimiter starts a fresh
    frame: that is the whole resynchronisation rule, so no input can desync
    it for longer than up to the next 0x00, and nothing raises.

    After feed_byte() returns FRAME, the frame is in .version, .kind, .seq,
    .msg_id, .payload_length and .payload (the bytes self.raw[4:4 + length],
    valid until the next byte). After a reject with a readable header, .header_valid is True and
    the same fields describe the rejected frame (a responder NACKs it).
    """

    def __init__(self):
        self.buffer = bytearray(MAX_ENCODED_BYTES)
        self.raw = bytearray(MAX_COBS_BYTES)
        self.raw_view = memoryview(self.raw)
        self.count = 0
        self.overflow = False
        self.counts = array("I", [0] * len(RESULT_NAMES))
        self.bytes_in = 0
        self.version = self.kind = self.seq = self.msg_id = 0
        self.payload_length = 0
        self.header_valid = False
        self.crc = 0  # the last frame's CRC: with seq and id, what identifies a retransmit

    @property
    def payload(self):
        """The last frame's payload: a view into the buffer (creating it allocates,
        so allocation-free code reads self.raw[4:4 + self.payload_length])."""
        return self.raw_view[HEADER_BYTES:HEADER_BYTES + self.payload_length]

    # -- statistics -------------------------------------------------------
    @property
    def frames(self):
        return self.counts[FRAME]

    @property
    def rejects(self):
        """Delimited chunks thrown away (each one is a resynchronisation)."""
        return sum(self.counts[REJECT_OVERSIZE:])

    def stats(self):
        result = {}
        for i in range(len(RESULT_NAMES)):
            result[RESULT_NAMES[i]] = self.counts[i]
        result["rejects"] = self.rejects
        result["bytes"] = self.bytes_in
        return result

    def reset(self):
        """Drops a partial frame (the counters stay)."""
        self.count = 0
        self.overflow = False

    # -- input ------------------------------------------------------------
    def feed_byte(self, byte):
        """EMPTY (0) while a frame is collecting, else a result code."""
        self.bytes_in += 1
        if byte:
            if self.count < MAX_ENCODED_BYTES:
                self.buffer[self.count] = byte
                self.count += 1
            else:
                self.overflow = True
            return EMPTY
        result = self._finish()
        self.counts[result] += 1
        self.count = 0
        self.overflow = False
        return result

    def feed(self, data):
        """Feeds a chunk; returns the list of valid Frames it completed."""
        frames = []
        buffer = self.buffer
        count = self.count
        for byte in data:
            if byte:
                if count < MAX_ENCODED_BYTES:
                    buffer[count] = byte
                    count += 1
                else:
                    self.overflow = True
                continue
            self.count = count
            result = self._finish()
            self.counts[result] += 1
            count = 0
            self.overflow = False
            if result == FRAME:
                frames.append(Frame(self.version, self.kind, self.seq, self.msg_id,
                                    bytes(self.payload)))
        self.count = count
        self.bytes_in += len(data)
        return frames

    def _finish(self):
        self.header_valid = False
        n = self.count
        if self.overflow:
            return REJECT_OVERSIZE
        if n == 0:
            return EMPTY
        if n < MIN_ENCODED_BYTES:
            return REJECT_SHORT
        buffer = self.buffer
        end = n - TRAILER_BYTES
        expected = trailer_value(buffer[end], buffer[end + 1], buffer[end + 2])
        if expected < 0 or crc16_update(INIT, buffer, 0, end) ^ XOR_OUT != expected:
            self._read_header(end)  # best effort: lets a responder NACK it
            return REJECT_CRC
        self.crc = expected
        raw_n = cobs_decode_into(self.raw, buffer, 0, end)
        if raw_n < 0:
            return REJECT_COBS
        if raw_n < HEADER_BYTES:
            return REJECT_SHORT
        raw = self.raw
        self._take_header(raw_n)
        msg_id = raw[3]
        if raw[0] != PROTOCOL_VERSION and msg_id != ID_HELLO and msg_id != ID_VERSION:
            return REJECT_VERSION
        kind = raw[1]
        if kind < COMMAND or kind > TELEMETRY:
            return REJECT_KIND
        id_kind = KIND_OF_ID[msg_id]
        if id_kind == 0:
            return REJECT_UNKNOWN_ID
        if id_kind != kind:
            return REJECT_KIND
        if PAYLOAD_SIZE[msg_id] != raw_n - HEADER_BYTES:
            return REJECT_LENGTH
        return FRAME

    def _take_header(self, raw_n):
        raw = self.raw
        self.version = raw[0]
        self.kind = raw[1]
        self.seq = raw[2]
        self.msg_id = raw[3]
        self.payload_length = raw_n - HEADER_BYTES
        self.header_valid = True

    def _read_header(self, end):
        raw_n = cobs_decode_into(self.raw, self.buffer, 0, end)
        if raw_n >= HEADER_BYTES:
            self._take_header(raw_n)
