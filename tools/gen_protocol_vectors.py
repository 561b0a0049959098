#!/usr/bin/env python3
"""Writes the protocol's golden vectors, tests/vectors/protocol_*.json, from
shared/protocol. The firmware's host tests replay them; tests/
test_protocol_vectors.py fails when the checked-in files are stale.

    python tools/gen_protocol_vectors.py          # rewrite the files
    python tools/gen_protocol_vectors.py --check  # exit 1 if they differ
"""
import json
import random
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from shared.protocol import frame as fr  # noqa: E402
from shared.protocol import messages as m  # noqa: E402
from shared.protocol.cobs import cobs_encode  # noqa: E402
from shared.protocol.crc16 import crc16  # noqa: E402
from shared.drive.robot import Robot  # noqa: E402

VECTORS = ROOT / "tests" / "vectors"


def frame_vector(spec, seq, values, version=m.PROTOCOL_VERSION):
    payload = spec.pack(values)
    wire = fr.encode_frame(spec.kind, seq, spec.msg_id, payload, version)
    return {
        "name": spec.name, "kind": spec.kind, "seq": seq, "msg_id": spec.msg_id,
        "version": version, "values": dict(zip(spec.field_names, values)),
        "payload_hex": payload.hex(), "wire_hex": wire.hex(),
    }


def frames():
    rng = random.Random(2024)
    out = []
    for spec in m.SPECS:
        lows = tuple(f[2] for f in spec.fields)
        highs = tuple(f[3] for f in spec.fields)
        rand = tuple(rng.randint(f[2], f[3]) for f in spec.fields)
        for seq, values in ((0, lows), (255, highs), (rng.randrange(256), rand)):
            out.append(frame_vector(spec, seq, values))
    return {
        "protocol_version": m.PROTOCOL_VERSION,
        "max_frame_bytes": m.MAX_FRAME_BYTES,
        "crc": {"name": "CRC-16/IBM-SDLC", "poly": "0x1021", "init": "0xFFFF",
                "refin": True, "refout": True, "xorout": "0xFFFF", "check": "0x906E",
                "samples": [{"data_hex": d.hex(), "crc": crc16(d)} for d in (
                    b"123456789", b"", b"\x00", b"\xff" * 4, bytes(range(1, 60)))]},
        "cobs": [{"raw_hex": d.hex(), "cobs_hex": cobs_encode(d).hex()} for d in (
            b"", b"\x00", b"\x00\x00", b"\x11\x22\x00\x33", b"\x11\x00\x00\x00",
            bytes(range(1, 255)), bytes(range(1, 256)), b"\x00" + bytes(range(1, 255)))],
        "frames": out,
    }


def decoder_streams():
    move = m.BY_NAME["MOVE"]
    good = fr.encode_frame(m.COMMAND, 1, move.msg_id, move.pack((200, 150)))
    telemetry = m.BY_NAME["TELEMETRY"]
    tel = fr.encode_frame(m.TELEMETRY, 7, telemetry.msg_id, telemetry.pack(tuple(range(11))))

    def reframe(raw):
        body = cobs_encode(raw)
        return body + bytes(fr.trailer_bytes(crc16(body))) + b"\x00"
    flipped = bytearray(good)
    flipped[4] ^= 0x01
    rng = random.Random(7)
    noise = bytes(rng.randrange(256) for _ in range(300))
    streams = {
        "one frame": good,
        "back to back": good + tel + good,
        "leading and doubled delimiters": b"\x00" + good + b"\x00\x00" + tel,
        "truncated then frame": good[:7] + good,
        "truncated with delimiter then frame": good[:7] + b"\x00" + good,
        "oversized then frame": b"\x42" * 100 + b"\x00" + good,
        "bit flip then frame": bytes(flipped) + good,
        "bad length then frame": reframe(bytes([1, 1, 2, move.msg_id, 1])) + good,
        "unknown id then frame": reframe(bytes([1, 1, 2, 0x3F])) + good,
        "wrong kind then frame": reframe(bytes([1, 2, 2, move.msg_id, 1, 2, 3, 4])) + good,
        "other version then frame": reframe(bytes([2, 1, 2, move.msg_id, 1, 2, 3, 4])) + good,
        "random noise then frame": noise + b"\x00" + good,
    }
    out = []
    for name, stream in streams.items():
        decoder = fr.FrameDecoder()
        got = decoder.feed(stream)
        counts = decoder.stats()
        del counts["bytes"], counts["rejects"]
        out.append({"name": name, "stream_hex": stream.hex(),
                    "frames": [{"kind": f.kind, "seq": f.seq, "msg_id": f.msg_id,
                                "payload_hex": bytes(f.payload).hex()} for f in got],
                    "counts": counts})
    return {"result_names": list(fr.RESULT_NAMES), "streams": out}


def semantics():
    """Command frames in, reply frames out, for behaviour that needs no physics."""
    scripts = {
        "hello then ping": [("HELLO", (0x0102,), 1), ("PING", (), 2)],
        "retransmit is re-acked, not re-executed": [
            ("HELLO", (3,), 4),
            ("MOVE", (100, 150), 5), ("MOVE", (100, 150), 5), ("MOVE", (100, 150), 6)],
        "out of range names the field": [("TURN", (90, 1000), 9), ("MOVE", (6000, 100), 10)],
        "heartbeat before hello: no session": [
            ("HEARTBEAT", (7, 1000), 1), ("HELLO", (7,), 2), ("HEARTBEAT", (7, 1000), 3)],
        "motion and settings before hello: no session": [
            ("MOVE", (100, 150), 1), ("SET_TELEMETRY", (10,), 2), ("PING", (), 3),
            ("GET_STATUS", (), 4), ("HELLO", (7,), 5), ("MOVE", (100, 150), 6)],
        "stop in any state": [("HELLO", (3,), 0),
                              ("DRIVE_OPEN_LOOP", (100, 100, 0), 1), ("MOVE", (100, 100), 2),
                              ("STOP", (), 3), ("GET_GAINS", (), 4), ("GET_PARAMS", (), 5)],
        "save: no session before hello, not while moving, then acked": [
            ("SAVE", (), 1), ("HELLO", (5,), 2), ("MOVE", (100, 150), 3), ("SAVE", (), 4),
            ("STOP", (), 5), ("SAVE", (), 6), ("GET_STATUS", (), 7)],
    }
    out = []
    for name, steps in scripts.items():
        responder = Robot(build_id=0x12345678)
        exchange = []
        for command, values, seq in steps:
            spec = m.BY_NAME[command]
            wire = fr.encode_frame(m.COMMAND, seq, spec.msg_id, spec.pack(values))
            exchange.append({"command": command, "send_hex": wire.hex(),
                             "reply_hex": responder.receive(wire, 0).hex()})
        out.append({"name": name, "build_id": 0x12345678, "now_ms": 0, "exchange": exchange})
    return {"scripts": out}


def build():
    return {
        "protocol_frames.json": frames(),
        "protocol_decoder.json": decoder_streams(),
        "protocol_semantics.json": semantics(),
    }


def render(data):
    return json.dumps(data, indent=1, sort_keys=True) + "\n"


def main(argv):
    check = "--check" in argv
    stale = []
    for name, data in build().items():
        path = VECTORS / name
        text = render(data)
        if check:
            if not path.exists() or path.read_text() != text:
                stale.append(name)
        else:
            VECTORS.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
            print("wrote", path.relative_to(ROOT))
    if stale:
        print("stale: %s (run python tools/gen_protocol_vectors.py)" % ", ".join(stale))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
