"""CRC-16/IBM-SDLC against its catalogue check value and a bitwise reference;
our COBS against the PyPI `cobs` package."""
import pytest
from cobs import cobs as reference_cobs
from hypothesis import given, settings, strategies as st

from shared.protocol.cobs import (CobsError, cobs_decode, cobs_decode_into, cobs_encode,
                                  encoded_length)
from shared.protocol.crc16 import CHECK, crc16


def crc16_bitwise(data):
    """The catalogue definition, bit by bit: poly 0x1021 reflected, init and xorout 0xFFFF."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
    return crc ^ 0xFFFF


def test_crc_check_value_is_the_catalogue_one():
    assert CHECK == 0x906E
    assert crc16(b"123456789") == 0x906E


def test_crc_of_nothing_and_a_known_string():
    assert crc16(b"") == 0x0000  # init 0xFFFF xor 0xFFFF
    assert crc16(b"123456789") == crc16_bitwise(b"123456789")


@given(st.binary(max_size=300))
def test_crc_table_matches_bitwise_definition(data):
    assert crc16(data) == crc16_bitwise(data)


@given(st.binary(max_size=100), st.integers(0, 100), st.integers(0, 100))
def test_crc_over_a_slice(data, a, b):
    a, b = sorted((min(a, len(data)), min(b, len(data))))
    assert crc16(data, a, b) == crc16_bitwise(data[a:b])


# Zero-heavy data makes the COBS corner cases (runs of zeros, 254-byte runs) likely.
cobs_data = st.one_of(
    st.binary(max_size=700),
    st.lists(st.sampled_from([0, 0, 1, 0xFF]), max_size=600).map(bytes),
    st.integers(0, 3).flatmap(lambda k: st.just(b"\x01" * (254 * k) + b"\x00" * k)),
    st.integers(250, 512).map(lambda n: bytes((i % 255) + 1 for i in range(n))),
)


@given(cobs_data)
@settings(max_examples=400)
def test_cobs_encode_matches_the_pypi_package(data):
    assert cobs_encode(data) == reference_cobs.encode(data)


@given(cobs_data)
@settings(max_examples=400)
def test_cobs_decode_inverts_the_pypi_encoder(data):
    encoded = reference_cobs.encode(data)
    assert b"\x00" not in cobs_encode(data)
    assert cobs_decode(encoded) == data
    assert len(encoded) <= encoded_length(len(data))


@given(st.binary(max_size=120))
@settings(max_examples=400)
def test_cobs_decode_accepts_exactly_what_the_pypi_decoder_accepts(data):
    try:
        expected = reference_cobs.decode(data)
    except reference_cobs.DecodeError:
        expected = None
    out = bytearray(len(data))
    n = cobs_decode_into(out, data)
    got = None if n < 0 else bytes(out[:n])
    assert got == expected


def test_cobs_decode_rejects_a_block_past_the_end_and_zero_bytes():
    with pytest.raises(CobsError):
        cobs_decode(b"\x05\x01\x02")
    with pytest.raises(CobsError):
        cobs_decode(b"\x02\x00")


@given(st.binary(max_size=60))
def test_cobs_decodes_in_place(data):
    buffer = bytearray(reference_cobs.encode(data))
    n = cobs_decode_into(buffer, buffer)
    assert bytes(buffer[:n]) == data
