#!/usr/bin/env python3
"""Writes docs/protocol.md's worked examples (section 10) from a real
exchange with the robot: each command's bytes go to shared/drive/robot.py's
Robot, and the block after it is the reply the robot actually sent (VERSION
with the capabilities it has, GAINS with the gains as applied, the NACK a
host of another protocol version gets, a TELEMETRY frame it emitted). So no
example can drift from the code: tests/test_protocol_docs.py fails when the
page differs from this output, and replays the same exchange on the
firmware ELF in simavr.

    python tools/doc_protocol_examples.py          # rewrite the examples in place
    python tools/doc_protocol_examples.py --print  # just print them"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from shared.drive.robot import Robot  # noqa: E402
from shared.protocol import frame as fr  # noqa: E402
from shared.protocol import messages as m  # noqa: E402
from shared.protocol.cobs import cobs_decode, cobs_encode  # noqa: E402
from shared.protocol.crc16 import crc16  # noqa: E402

DOC = Path(__file__).resolve().parent.parent / "docs" / "protocol.md"
BEGIN = "<!-- worked examples: tools/doc_protocol_examples.py writes from here -->"
END = "<!-- worked examples: to here -->"
BUILD_ID = 0xA1E00001      # the examples' robot; a real board's is its commit
SESSION = 0x1234
OLD_VERSION = 1            # a host written from the first page
GAINS = (524288, 66, 65536, 1310720, 0, 88474, 0, 1966, 9830, 87381, 22, 10923)
# (what the text says about it, command name, seq, values, header version);
# the robot's reply to each follows it.
EXCHANGE = (
    ("PING works before HELLO", "PING", 7, (), m.PROTOCOL_VERSION),
    ("HELLO: the robot answers VERSION", "HELLO", 0, (SESSION,), m.PROTOCOL_VERSION),
    ("the watchdog at its default (0: 250 ms)", "HEARTBEAT", 1, (SESSION, 0),
     m.PROTOCOL_VERSION),
    ("MOVE 200 mm at 150 mm/s", "MOVE", 18, (200, 150), m.PROTOCOL_VERSION),
    ("TURN while MOVING: refused, busy", "TURN", 19, (-90, 90), m.PROTOCOL_VERSION),
    ("SET_GAINS mid-motion", "SET_GAINS", 33, GAINS, m.PROTOCOL_VERSION),
    ("GET_GAINS reads back the gains as applied (quantised)", "GET_GAINS", 34, (),
     m.PROTOCOL_VERSION),
    ("STOP", "STOP", 35, (), m.PROTOCOL_VERSION),
    ("a version-1 host's GET_STATUS: NACK protocol version, in version 1", "GET_STATUS", 36,
     (), OLD_VERSION),
    ("telemetry at 10 Hz", "SET_TELEMETRY", 37, (10,), m.PROTOCOL_VERSION),
)
TELEMETRY_AT_MS = 1000
TELEMETRY_TICKS = (94, 93)


def block(frame, note):
    """One example: the message, header || payload, COBS, CRC, trailer, wire."""
    spec = m.BY_ID[frame.msg_id]
    values = spec.unpack(frame.payload)
    words = ["%s=%d" % pair for pair in zip(spec.field_names, values)]
    if frame.version != m.PROTOCOL_VERSION:
        words.append("version=%d" % frame.version)
    raw = bytes([frame.version, frame.kind, frame.seq, frame.msg_id]) + bytes(frame.payload)
    body = cobs_encode(raw)
    crc = crc16(body)
    wire = body + bytes(fr.trailer_bytes(crc)) + b"\x00"
    return "\n".join([
        "```text",
        "# %s" % note,
        " ".join(["example:", spec.name, "seq=%d" % frame.seq] + words),
        "raw:     " + raw.hex(" "),
        "cobs:    " + body.hex(" "),
        "crc:     0x%04X" % crc,
        "trailer: " + bytes(fr.trailer_bytes(crc)).hex(" "),
        "wire:    " + wire.hex(" "),
        "```"])


def exchange():
    """[(note, frame)] of the whole exchange, commands and the robot's replies."""
    robot = Robot(build_id=BUILD_ID)
    decoder = fr.FrameDecoder()
    out = []
    for note, name, seq, values, version in EXCHANGE:
        spec = m.BY_NAME[name]
        payload = spec.pack(values)
        out.append((note, fr.Frame(version, m.COMMAND, seq, spec.msg_id, payload)))
        reply = robot.receive(fr.encode_frame(m.COMMAND, seq, spec.msg_id, payload, version), 0)
        # Our decoder takes only our version's frames (and VERSION's), as the
        # host of the other version takes only its own: read those raw.
        replies = decoder.feed(reply) if version == m.PROTOCOL_VERSION else raw_frames(reply)
        assert len(replies) == 1, name
        out.append(("the robot's reply", replies[0]))
    telemetry = decoder.feed(bytes(robot.tick(TELEMETRY_AT_MS, *TELEMETRY_TICKS)))
    assert len(telemetry) == 1
    out.append(("the first TELEMETRY frame after it", telemetry[0]))
    return out


def raw_frames(data):
    """The frames in data, 0x00-delimited, CRC checked, any version."""
    frames = []
    for chunk in bytes(data).split(b"\x00"):
        if not chunk:
            continue
        body = chunk[:-fr.TRAILER_BYTES]
        assert bytes(fr.trailer_bytes(crc16(body))) == chunk[-fr.TRAILER_BYTES:]
        raw = cobs_decode(body)
        frames.append(fr.Frame(raw[0], raw[1], raw[2], raw[3], raw[4:]))
    return frames


def text():
    return "\n".join(block(frame, note) for note, frame in exchange())


def main(argv):
    if "--print" in argv:
        print(text())
        return 0
    doc = DOC.read_text()
    start = doc.index(BEGIN) + len(BEGIN)
    end = doc.index(END)
    DOC.write_text(doc[:start] + "\n" + text() + "\n" + doc[end:])
    print("rewrote the worked examples in", DOC.name)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
