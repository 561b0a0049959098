"""docs/protocol.md says what the code does: its tables match the message
table, and every worked hex example is re-encoded and compared byte for byte."""
import re
import struct

from conftest import REPO_ROOT
from shared.protocol import frame as fr
from shared.protocol import messages as m
from shared.protocol.cobs import cobs_encode
from shared.protocol.crc16 import crc16

DOC = (REPO_ROOT / "docs" / "protocol.md").read_text()
TYPES = {"B": "u8", "b": "i8", "H": "u16", "h": "i16", "I": "u32", "i": "i32"}


def test_the_check_value_and_crc_parameters_are_stated():
    assert "CRC-16/IBM-SDLC" in DOC
    assert "0x906E" in DOC and crc16(b"123456789") == 0x906E
    assert "polynomial 0x1021, initial value 0xFFFF" in DOC
    assert "final XOR 0xFFFF" in DOC


def test_every_message_is_in_the_summary_table():
    for spec in m.SPECS:
        row = "| 0x%02X | %s | %s | %d | %d | %s |" % (
            spec.msg_id, spec.name, m.KIND_NAMES[spec.kind], spec.size,
            fr.frame_length(spec.size), spec.reply or "—")
        assert row in DOC, row


def test_every_field_of_every_message_is_documented_with_offset_type_and_range():
    for spec in m.SPECS:
        heading = "#### 0x%02X %s" % (spec.msg_id, spec.name)
        assert heading in DOC, heading
        section = DOC.split(heading, 1)[1].split("####", 1)[0]
        offset = 0
        for field in spec.fields:
            row = "| %d | %s | %s | %d..%d |" % (offset, field[0], TYPES[field[1]],
                                                  field[2], field[3])
            assert row in section, (spec.name, row)
            offset += struct.calcsize("<" + field[1])
        if not spec.fields:
            assert "No payload." in section


def test_every_error_code_and_state_is_documented():
    for code, name in m.ERROR_NAMES.items():
        assert re.search(r"^\| %d \| %s \|" % (code, re.escape(name)), DOC, re.M), name
    for value, name in m.STATE_NAMES.items():
        assert re.search(r"^\| %d \| %s \|" % (value, name), DOC, re.M), name


def test_size_limits_stated_are_the_real_ones():
    assert "at most **62 bytes**" in DOC and m.MAX_FRAME_BYTES == 62
    assert "a payload at most 53 bytes" in DOC and fr.MAX_PAYLOAD_BYTES == 53
    assert "costs 9 bytes beyond its payload" in DOC and fr.FRAME_OVERHEAD_BYTES == 9


def examples():
    blocks = re.findall(r"```text\n(?:# [^\n]*\n)?(example:.*?)```", DOC, re.S)
    assert len(blocks) >= 8
    for block in blocks:
        lines = dict(line.split(":", 1) for line in block.strip().splitlines())
        words = lines["example"].split()
        name, seq = words[0], int(words[1].split("=")[1])
        values = dict(w.split("=") for w in words[2:])
        yield name, seq, values, {k: v.strip() for k, v in lines.items() if k[0] != "#"}


def test_every_worked_example_matches_the_encoder_byte_for_byte():
    seen = set()
    for name, seq, values, lines in examples():
        spec = m.BY_NAME[name]
        version = int(values.pop("version", m.PROTOCOL_VERSION))  # a frame of another version
        assert sorted(values) == sorted(spec.field_names), name
        payload = spec.pack(tuple(int(values[f]) for f in spec.field_names))
        raw = bytes([version, spec.kind, seq, spec.msg_id]) + payload
        body = cobs_encode(raw)
        crc = crc16(body)
        wire = fr.encode_frame(spec.kind, seq, spec.msg_id, payload, version)
        assert lines["raw"] == raw.hex(" "), name
        assert lines["cobs"] == body.hex(" "), name
        assert lines["crc"] == "0x%04X" % crc, name
        assert lines["trailer"] == bytes(fr.trailer_bytes(crc)).hex(" "), name
        assert lines["wire"] == wire.hex(" "), name
        if version == m.PROTOCOL_VERSION:
            decoded = fr.FrameDecoder().feed(bytes.fromhex(lines["wire"]))
            assert len(decoded) == 1 and decoded[0].payload == payload
        seen.add(name)
    assert {"PING", "MOVE", "ACK", "NACK", "TELEMETRY", "HELLO", "VERSION", "GAINS"} <= seen


def test_the_worked_examples_are_the_robots_own_replies():
    """Section 10 is tools/doc_protocol_examples.py's output: an exchange run
    on shared/drive/robot.py, so each reply shown is the one the robot sends."""
    from tools.doc_protocol_examples import BEGIN, END, text
    section = DOC[DOC.index(BEGIN) + len(BEGIN):DOC.index(END)]
    assert section.strip() == text().strip(), "run python tools/doc_protocol_examples.py"


def test_the_version_and_gains_examples_say_what_a_robot_answers():
    """The two the issue found wrong: VERSION's capabilities are the robot's
    (63: every CAP_ bit), and GAINS is the applied read-back, which differs
    from what SET_GAINS sent where a gain is off its format's steps."""
    found = {name: (values, seq) for name, seq, values, _ in examples()}
    from shared.drive.robot import DEFAULT_CAPABILITIES
    assert int(found["VERSION"][0]["capabilities"]) == DEFAULT_CAPABILITIES == 63
    assert int(found["VERSION"][0]["protocol_version"]) == m.PROTOCOL_VERSION
    sent, read = found["SET_GAINS"][0], found["GAINS"][0]
    assert sent != read and set(sent) == set(read)
    version_nack = [values for name, seq, values, _ in examples()
                    if name == "NACK" and values.get("version")]
    assert version_nack and int(version_nack[0]["error"]) == m.ERR_VERSION
    assert int(version_nack[0]["detail"]) == m.PROTOCOL_VERSION


def test_cobs_examples_in_the_text():
    for raw, encoded in (("11 22 00 33", "03 11 22 02 33"), ("00", "01 01")):
        assert "`%s` → `%s`" % (raw, encoded) in DOC
        assert cobs_encode(bytes.fromhex(raw)).hex(" ") == encoded
    assert cobs_encode(b"") == b"\x01"
