"""Frames: layout, size limit, the streaming decoder's resync and counters,
and what bit errors it detects."""
import itertools
import random
import struct

import pytest
from hypothesis import given, settings, strategies as st

from conftest import run_micropython
from host.link.faults import flip_burst
from shared.protocol import frame as fr
from shared.protocol import messages as m
from shared.protocol.cobs import cobs_decode
from shared.protocol.crc16 import crc16


def values_for(spec):
    return st.tuples(*[st.integers(f[2], f[3]) for f in spec.fields])


any_message = st.sampled_from(m.SPECS).flatmap(
    lambda spec: st.tuples(st.just(spec), st.integers(0, 255), values_for(spec)))


def encode(spec, seq, values):
    return fr.encode_frame(spec.kind, seq, spec.msg_id, spec.pack(values))


def test_every_message_fits_the_uno_rx_ring():
    for spec in m.SPECS:
        assert spec.size <= fr.MAX_PAYLOAD_BYTES, spec
        assert fr.frame_length(spec.size) <= m.MAX_FRAME_BYTES == 62, spec


@given(any_message)
@settings(max_examples=300)
def test_frame_layout_is_cobs_of_header_and_payload_then_trailer_then_zero(message):
    spec, seq, values = message
    wire = encode(spec, seq, values)
    assert len(wire) == fr.frame_length(spec.size) <= 62
    assert wire[-1] == 0 and 0 not in wire[:-1]
    body, trailer = wire[:-4], wire[-4:-1]
    crc = crc16(body)
    assert tuple(trailer) == (0x80 | crc & 0x7F, 0x80 | (crc >> 7) & 0x7F, 0x80 | crc >> 14)
    raw = cobs_decode(body)
    assert raw[:4] == bytes([m.PROTOCOL_VERSION, spec.kind, seq, spec.msg_id])
    assert raw[4:] == struct.pack(spec.layout, *values)


@given(any_message)
@settings(max_examples=300)
def test_round_trip(message):
    spec, seq, values = message
    frames = fr.FrameDecoder().feed(encode(spec, seq, values))
    assert len(frames) == 1
    got = frames[0]
    assert (got.kind, got.seq, got.msg_id) == (spec.kind, seq, spec.msg_id)
    assert spec.unpack(got.payload) == values


@given(st.lists(any_message, min_size=1, max_size=8), st.lists(st.integers(1, 70), max_size=40))
@settings(max_examples=200)
def test_chunking_does_not_matter(messages, cuts):
    stream = b"".join(encode(*msg) for msg in messages)
    decoder = fr.FrameDecoder()
    frames, at = [], 0
    for cut in cuts + [len(stream)]:
        frames += decoder.feed(stream[at:at + cut])
        at += cut
    frames += decoder.feed(stream[at:])
    assert [(f.seq, f.msg_id, f.payload) for f in frames] == [
        (seq, spec.msg_id, spec.pack(values)) for spec, seq, values in messages]


@given(st.binary(max_size=2000))
@settings(max_examples=500)
def test_decoder_never_raises_and_counts_every_delimited_chunk(data):
    decoder = fr.FrameDecoder()
    frames = decoder.feed(data)
    assert sum(decoder.counts) == data.count(0)
    assert decoder.frames == len(frames)


@given(st.binary(max_size=300), any_message)
@settings(max_examples=300)
def test_any_garbage_then_a_delimiter_then_a_frame_decodes_the_frame(garbage, message):
    decoder = fr.FrameDecoder()
    decoder.feed(garbage + b"\x00")
    frames = decoder.feed(encode(*message))
    assert len(frames) == 1 and frames[0].seq == message[1]


def test_decoder_byte_api_matches_chunk_api():
    spec = m.BY_NAME["TELEMETRY"]
    wire = encode(spec, 9, tuple(range(len(spec.fields))))
    decoder = fr.FrameDecoder()
    results = [decoder.feed_byte(b) for b in wire]
    assert results[-1] == fr.FRAME and not any(results[:-1])
    assert bytes(decoder.payload) == spec.pack(tuple(range(len(spec.fields))))


PING = m.BY_NAME["PING"]
MOVE = m.BY_NAME["MOVE"]


def reframe(raw):
    """Any raw bytes (header + payload) framed with a correct trailer."""
    from shared.protocol.cobs import cobs_encode
    body = cobs_encode(raw)
    return body + bytes(fr.trailer_bytes(crc16(body))) + b"\x00"


GOOD = fr.encode_frame(m.COMMAND, 1, MOVE.msg_id, MOVE.pack((200, 150)))
V = m.PROTOCOL_VERSION
BAD_CASES = {
    "two delimiters in a row": (b"\x00", fr.EMPTY),
    "truncated frame": (GOOD[:5] + b"\x00", fr.REJECT_SHORT),
    "truncated frame, long enough": (GOOD[:9] + b"\x00", fr.REJECT_CRC),
    "oversized frame": (b"\x11" * 200 + b"\x00", fr.REJECT_OVERSIZE),
    "bad CRC": (GOOD[:3] + bytes([GOOD[3] ^ 0x04]) + GOOD[4:], fr.REJECT_CRC),
    "malformed trailer": (GOOD[:-2] + b"\x7f\x00", fr.REJECT_CRC),
    "bad length": (reframe(bytes([V, m.COMMAND, 1, MOVE.msg_id, 1, 2, 3])), fr.REJECT_LENGTH),
    "header shorter than 4 bytes": (reframe(b"\x01\x01\x01"), fr.REJECT_SHORT),
    "unknown id": (reframe(bytes([V, m.COMMAND, 1, 0x3F])), fr.REJECT_UNKNOWN_ID),
    "kind wrong for the id": (reframe(bytes([V, m.REPLY, 1, PING.msg_id])), fr.REJECT_KIND),
    "unknown kind": (reframe(bytes([V, 9, 1, PING.msg_id])), fr.REJECT_KIND),
    "other protocol version": (reframe(bytes([V + 1, m.COMMAND, 1, PING.msg_id])), fr.REJECT_VERSION),
    "CRC right but not COBS": (b"\x09\x01\x02\x03\x04" + bytes(
        fr.trailer_bytes(crc16(b"\x09\x01\x02\x03\x04"))) + b"\x00", fr.REJECT_COBS),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_each_kind_of_garbage_is_counted_and_the_next_frame_decodes(case):
    garbage, kind = BAD_CASES[case]
    decoder = fr.FrameDecoder()
    assert decoder.feed(garbage) == []
    assert decoder.counts[kind] == 1
    assert sum(decoder.counts) == 1
    frames = decoder.feed(GOOD)
    assert len(frames) == 1 and MOVE.unpack(frames[0].payload) == (200, 150)


def test_a_rejected_frame_keeps_a_readable_header_for_the_nack():
    decoder = fr.FrameDecoder()
    corrupt = bytearray(GOOD)
    corrupt[-2] ^= 0x01  # the trailer: the CRC no longer matches
    for b in corrupt:
        result = decoder.feed_byte(b)
    assert result == fr.REJECT_CRC
    assert decoder.header_valid and decoder.seq == 1 and decoder.msg_id == MOVE.msg_id


def test_hello_and_version_pass_whatever_the_version_byte():
    hello = fr.encode_frame(m.COMMAND, 3, m.ID_HELLO, struct.pack("<H", 7), version=9)
    frames = fr.FrameDecoder().feed(hello)
    assert len(frames) == 1 and frames[0].version == 9


def test_payload_over_the_limit_is_refused_by_the_encoder():
    with pytest.raises(ValueError):
        fr.encode_frame(m.COMMAND, 0, PING.msg_id, bytes(fr.MAX_PAYLOAD_BYTES + 1))


# -- error detection: the guarantees, checked exhaustively on real frames --

def sample_frames():
    rng = random.Random(3)
    frames = []
    for spec in m.SPECS:
        values = tuple(rng.randint(f[2], f[3]) for f in spec.fields)
        frames.append(encode(spec, rng.randrange(256), values))
    return frames


def accepted_wrong(original, corrupted):
    frames = fr.FrameDecoder().feed(bytes(corrupted))
    reference = fr.FrameDecoder().feed(original)[0]
    return [f for f in frames if (f.kind, f.seq, f.msg_id, f.payload) !=
            (reference.kind, reference.seq, reference.msg_id, reference.payload)]


def test_every_one_and_two_bit_error_is_detected():
    for wire in sample_frames()[:8]:
        bits = (len(wire) - 1) * 8  # the delimiter is the frame boundary, not data
        for i in range(bits):
            one = bytearray(wire)
            one[i // 8] ^= 1 << (i % 8)
            assert not accepted_wrong(wire, one)
        for i, j in itertools.combinations(range(bits), 2):
            two = bytearray(wire)
            two[i // 8] ^= 1 << (i % 8)
            two[j // 8] ^= 1 << (j % 8)
            assert not accepted_wrong(wire, two), (wire.hex(), i, j)


def test_three_bit_errors_and_bursts_up_to_16_bits_are_detected_seeded_sample():
    rng = random.Random(11)
    frames = sample_frames()
    for trial in range(6000):
        wire = rng.choice(frames)
        corrupted = bytearray(wire)
        bits = (len(wire) - 1) * 8
        if trial % 2:
            for bit in rng.sample(range(bits), 3):
                corrupted[bit // 8] ^= 1 << (bit % 8)
        else:
            body = corrupted[:-1]
            flip_burst(body, rng, rng.randrange(2, 17))
            corrupted[:-1] = body
        assert not accepted_wrong(wire, corrupted), (wire.hex(), corrupted.hex())


def test_garbage_is_almost_never_a_frame_seeded_sample():
    rng = random.Random(5)
    decoder = fr.FrameDecoder()
    chunks = 20000
    for _ in range(chunks):
        decoder.feed(bytes(rng.randrange(1, 256) for _ in range(rng.randrange(8, 62))) + b"\x00")
    assert decoder.frames == 0


# -- MicroPython: same bytes, and no allocation per byte --

MICROPYTHON_DECODE = r"""
import gc
from shared.protocol.frame import FrameDecoder, FrameEncoder, FRAME
from shared.protocol import messages as m
enc = FrameEncoder()
spec = m.BY_NAME["TELEMETRY"]
wire = bytes(enc.encode(m.TELEMETRY, 5, spec.msg_id, spec.pack(tuple(range(11)))))
print("wire", wire.hex())
d = FrameDecoder()
stream = wire + b"\x13\x37\x00" + wire[:12] + b"\x00" + wire
for b in stream:
    d.feed_byte(b)
gc.collect()
before = gc.mem_alloc()
frames = 0
for i in range(20):
    for b in stream:
        if d.feed_byte(b) == FRAME:
            frames += 1
after = gc.mem_alloc()
print("frames", frames, "alloc", after - before)
print("counts", list(d.counts))
"""


def test_micropython_encodes_the_same_bytes_and_decodes_without_allocating(micropython):
    result = run_micropython(micropython, MICROPYTHON_DECODE)
    assert result.returncode == 0, result.stdout + result.stderr
    lines = dict(line.split(" ", 1) for line in result.stdout.splitlines())
    spec = m.BY_NAME["TELEMETRY"]
    assert lines["wire"] == encode(spec, 5, tuple(range(11))).hex()
    frames, alloc = lines["frames"].split(" alloc ")
    assert int(frames) == 40
    assert int(alloc) == 0
    counts = eval(lines["counts"])
    assert counts[fr.FRAME] == 42 and counts[fr.REJECT_SHORT] == 21 and counts[fr.REJECT_CRC] == 21
