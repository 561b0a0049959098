"""The C++ protocol core (firmware_arduino/alex/src/crc16.h, cobs.h, frame.h,
endpoint.h and the generated protocol_table.h) against shared/protocol, under
the host g++ with AddressSanitizer and UBSan (firmware_arduino/test/
protocol_host.cpp answers one request a line):
  * the golden vectors tests/vectors/protocol_frames.json (CRC, COBS, every
    frame encoded byte-exact) and protocol_decoder.json (the same frames and
    the same per-reject counts);
  * random data, frames and damaged streams: the same bytes and counters as
    frame.py's FrameDecoder and messages.py's range checks;
  * the endpoint's own rules (dedupe, advisory NACKs, the leading 0x00) with a
    stub handler, and the same stub over shared/protocol/endpoint.py on random
    byte streams: identical output bytes and counters;
  * a seeded fuzz run: 10^6 random and mutated chunks, no sanitizer finding.
protocol_semantics.json needs the robot's command handler (the drive brain's
port), so it is not replayed here."""
import json
import random
import subprocess
import sys
import time

import pytest

from conftest import REPO_ROOT, VECTORS_DIR, host_driver, require_tool
from shared.protocol import frame as fr
from shared.protocol import messages as m
from shared.protocol.cobs import cobs_decode_into, cobs_encode
from shared.protocol.crc16 import crc16
from shared.protocol.endpoint import Endpoint

SOURCE = REPO_ROOT / "firmware_arduino" / "test" / "protocol_host.cpp"
TYPE_RANGE = {"B": (0, 0xFF), "b": (-0x80, 0x7F), "H": (0, 0xFFFF), "h": (-0x8000, 0x7FFF),
              "I": (0, 0xFFFFFFFF), "i": (-0x80000000, 0x7FFFFFFF)}
COMMANDS = [s for s in m.SPECS if s.kind == m.COMMAND]
FUZZ_SEED = 20261217
FUZZ_CHUNKS = 10 ** 6


def hx(data):
    return bytes(data).hex() or "-"


def test_generated_table_is_not_stale():
    result = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "gen_firmware_protocol.py"),
                             "--check"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return host_driver(tmp_path_factory, SOURCE)


# -- CRC, COBS, frames --------------------------------------------------------------
def test_crc_and_cobs_vectors_and_random_data(host):
    vectors = json.loads((VECTORS_DIR / "protocol_frames.json").read_text())
    rng = random.Random(1)
    crc_data = [bytes.fromhex(s["data_hex"]) for s in vectors["crc"]["samples"]]
    crc_data += [bytes(rng.randrange(256) for _ in range(rng.randrange(80))) for _ in range(300)]
    raws = [bytes.fromhex(c["raw_hex"]) for c in vectors["cobs"]]
    raws += [bytes(rng.choice((0, rng.randrange(256))) for _ in range(rng.randrange(260)))
             for _ in range(300)]
    garbage = [bytes(rng.randrange(256) for _ in range(rng.randrange(70))) for _ in range(300)]
    lines = (["C " + hx(d) for d in crc_data] + ["E " + hx(r) for r in raws]
             + ["D " + hx(cobs_encode(r)) for r in raws] + ["D " + hx(g) for g in garbage])
    out = iter(host(lines))
    for sample, data in zip(vectors["crc"]["samples"] + [None] * 300, crc_data):
        expected = sample["crc"] if sample else crc16(data)
        assert next(out) == "C %d %d" % (expected, expected), data.hex()
    assert crc16(b"123456789") == 0x906E
    for index, raw in enumerate(raws):
        expected = vectors["cobs"][index]["cobs_hex"] if index < len(vectors["cobs"]) else None
        assert next(out) == "E " + (expected or hx(cobs_encode(raw))), raw.hex()
    for raw in raws:
        assert next(out) == "D " + hx(raw)
    for data in garbage:
        buffer = bytearray(len(data) + 1)
        n = cobs_decode_into(buffer, data)
        assert next(out) == "D " + ("-1" if n < 0 else hx(buffer[:n])), data.hex()


def test_every_frame_vector_encodes_byte_exact(host):
    frames = json.loads((VECTORS_DIR / "protocol_frames.json").read_text())["frames"]
    assert len(frames) == 3 * len(m.SPECS)
    lines = []
    for f in frames:
        for lead in (0, 1):
            lines.append("F %d %d %d %d %s %d" % (f["version"], f["kind"], f["seq"], f["msg_id"],
                                                  f["payload_hex"] or "-", lead))
    out = host(lines)
    for index, f in enumerate(frames):
        assert out[2 * index] == "F " + f["wire_hex"], f["name"]
        assert out[2 * index + 1] == "F 00" + f["wire_hex"], f["name"]


def test_random_frames_encode_as_frame_py_does_and_oversize_is_refused(host):
    rng = random.Random(2)
    cases = []
    for _ in range(500):
        size = rng.randrange(fr.MAX_PAYLOAD_BYTES + 1)
        cases.append((rng.randrange(256), rng.randrange(256), rng.randrange(256), rng.randrange(256),
                      bytes(rng.choice((0, rng.randrange(256))) for _ in range(size))))
    lines = ["F %d %d %d %d %s 0" % (c[0], c[1], c[2], c[3], hx(c[4])) for c in cases]
    lines.append("F 1 1 0 8 %s 0" % ("11" * (fr.MAX_PAYLOAD_BYTES + 1)))
    out = host(lines)
    for line, (version, kind, seq, msg_id, payload) in zip(out, cases):
        assert line == "F " + fr.encode_frame(kind, seq, msg_id, payload, version).hex()
        assert len(line) // 2 - 1 <= m.MAX_FRAME_BYTES
    assert out[-1] == "F -"  # frame.py raises; the C++ encoder returns 0 bytes


def decoded_lines(stream):
    decoder = fr.FrameDecoder()
    lines = ["S %d %d %d %d %s" % (f.kind, f.seq, f.msg_id, f.version, hx(f.payload))
             for f in decoder.feed(stream)]
    lines.append("N " + " ".join(str(c) for c in decoder.counts) + " %d" % decoder.bytes_in)
    return lines


def test_decoder_streams_vectors(host):
    data = json.loads((VECTORS_DIR / "protocol_decoder.json").read_text())
    assert data["result_names"] == list(fr.RESULT_NAMES)
    out = host(["S " + s["stream_hex"] for s in data["streams"]])
    at = 0
    for stream in data["streams"]:
        for f in stream["frames"]:
            assert out[at].startswith("S %d %d %d " % (f["kind"], f["seq"], f["msg_id"])), stream["name"]
            assert out[at].split()[-1] == (f["payload_hex"] or "-"), stream["name"]
            at += 1
        counts = [stream["counts"][name] for name in fr.RESULT_NAMES]
        assert out[at] == "N %s %d" % (" ".join(map(str, counts)), len(stream["stream_hex"]) // 2), \
            stream["name"]
        at += 1
    assert at == len(out)


def random_values(rng, spec, in_range=0.8):
    values = []
    for name, code, low, high in spec.fields:
        if rng.random() < in_range:
            values.append(rng.choice((low, high, rng.randint(low, high))))
        else:
            t_low, t_high = TYPE_RANGE[code]
            values.append(rng.choice((max(t_low, low - 1), min(t_high, high + 1),
                                      rng.randint(t_low, t_high))))
    return tuple(values)


def damaged(rng, wire):
    wire = bytearray(wire)
    for _ in range(rng.randint(1, 3)):
        what = rng.randrange(5)
        at = rng.randrange(len(wire))
        if what == 0:
            wire[at] ^= 1 << rng.randrange(8)
        elif what == 1:
            del wire[at:]
        elif what == 2:
            del wire[at]
        elif what == 3:
            wire.insert(at, rng.randrange(256))
        else:
            wire[at] = 0
        if not wire:
            break
    return bytes(wire)


def random_frame(rng):
    """A frame of any message (mostly commands), sometimes with another version,
    kind, or payload size; or garbage under a well-formed trailer."""
    spec = rng.choice(COMMANDS if rng.random() < 0.8 else m.SPECS)
    payload = spec.pack(random_values(rng, spec))
    kind, version, msg_id = spec.kind, m.PROTOCOL_VERSION, spec.msg_id
    roll = rng.random()
    if roll < 0.05:
        version = rng.randrange(256)
    elif roll < 0.1:
        kind = rng.randrange(5)
    elif roll < 0.15:
        payload = payload[:-1] if payload and rng.random() < 0.5 else payload + b"\x07"
    elif roll < 0.2:
        msg_id = rng.randrange(256)
    elif roll < 0.25:
        body = bytes(rng.randrange(1, 256) for _ in range(rng.randint(5, fr.MAX_COBS_BYTES)))
        return body + bytes(fr.trailer_bytes(crc16(body))) + b"\x00"
    return fr.encode_frame(kind, rng.randrange(8), msg_id, payload[:fr.MAX_PAYLOAD_BYTES], version)


def random_stream(rng):
    parts = []
    for _ in range(rng.randint(1, 12)):
        roll = rng.random()
        if roll < 0.45:
            parts.append(random_frame(rng))
        elif roll < 0.7:
            parts.append(damaged(rng, random_frame(rng)))
        elif roll < 0.8 and parts:
            parts.append(parts[-1])  # a retransmit
        elif roll < 0.9:
            parts.append(bytes(rng.choice((0, rng.randrange(256))) for _ in range(rng.randrange(100))))
        else:
            parts.append(b"\x00" * rng.randint(1, 3))
    return b"".join(parts)


def test_decoder_matches_frame_py_on_random_streams(host):
    rng = random.Random(3)
    streams = [random_stream(rng) for _ in range(2000)]
    out = host(["S " + hx(s) for s in streams])
    expected = [line for s in streams for line in decoded_lines(s)]
    assert out == expected
    counts = [0] * len(fr.RESULT_NAMES)
    for line in expected:
        if line.startswith("N "):
            counts = [a + int(b) for a, b in zip(counts, line.split()[1:])]
    assert all(counts[i] > 0 for i in range(len(counts))), dict(zip(fr.RESULT_NAMES, counts))


def test_range_checks_name_the_field_as_messages_py_does(host):
    rng = random.Random(4)
    cases = []
    for spec in COMMANDS:
        for _ in range(200 if spec.fields else 1):
            values = random_values(rng, spec, in_range=0.7)
            cases.append((spec, values))
    out = host(["R %d %s" % (spec.msg_id, hx(spec.pack(values))) for spec, values in cases])
    for line, (spec, values) in zip(out, cases):
        assert line == "R %d" % spec.out_of_range(values), (spec.name, values)
    assert {line for line in out} >= {"R -1", "R 0", "R 1", "R 11"}


# -- the endpoint ---------------------------------------------------------------------
def sat16(value):
    return min(value, 0xFFFF)


class StubHandler:
    """The same rules as StubHandler in protocol_host.cpp: a handler that uses
    every part of the endpoint (range NACKs, HELLO's forget_history, CLEAR's
    clear_counters, no reply at all for STOP, a STATUS full of link counters,
    GAINS as the largest reply, a state that moves) and nothing of the robot."""

    def __init__(self):
        self.state = 0
        self.executed = 0
        self.endpoint = None

    def handle_command(self, spec, values, seq, now_ms):
        ep = self.endpoint
        self.executed += 1
        bad = spec.out_of_range(values)
        if bad >= 0:
            reply = ep.nack(seq, spec.msg_id, m.ERR_OUT_OF_RANGE, bad)
        elif spec.name == "HELLO":
            ep.forget_history()
            reply = ep.reply(seq, "VERSION", (m.PROTOCOL_VERSION, 0x12345678, 0x1F,
                                              m.MAX_FRAME_BYTES, values[0]))
        elif spec.name == "CLEAR":
            ep.clear_counters()
            reply = ep.ack(seq, spec.msg_id)
        elif spec.name == "STOP":
            reply = b""
        elif spec.name == "GET_STATUS":
            d = ep.decoder
            reply = ep.reply(seq, "STATUS", (
                self.state, ep.last_error, self.executed, now_ms & 0x7FFFFFFF,
                d.bytes_in & 0x7FFFFFFF, ep.telemetry_seq, spec.size, now_ms,
                sat16(d.counts[fr.FRAME]), sat16(d.counts[fr.REJECT_CRC]),
                sat16(d.rejects - d.counts[fr.REJECT_CRC]), sat16(ep.nacks_sent),
                sat16(ep.duplicates), len(ep.history), 0, 0))
        elif spec.name == "GET_GAINS":  # the largest reply: a 54-byte frame
            reply = ep.reply(seq, "GAINS", tuple(seq * 1000 + i + self.executed for i in range(6))
                             + (seq & 1,) + tuple(0x01000000 * i + seq for i in range(5)))
        elif spec.name == "MOVE" and self.executed % 3 == 0:
            reply = ep.nack(seq, spec.msg_id, m.ERR_BUSY)
        else:
            reply = ep.ack(seq, spec.msg_id)
        self.state = (self.state + seq + spec.msg_id) % 6
        return reply


class PythonSide:
    """The same requests through shared/protocol/endpoint.py."""

    def __init__(self, now_ms=0):
        self.handler = StubHandler()
        self.endpoint = Endpoint(self.handler, now_ms)
        self.handler.endpoint = self.endpoint

    def answer(self, line):
        op = line.split()
        ep = self.endpoint
        if op[0] == "P":
            self.__init__(int(op[1]))
            return "P"
        if op[0] == "X":
            return "O " + hx(ep.receive(b"" if op[2] == "-" else bytes.fromhex(op[2]), int(op[1])))
        if op[0] == "T":
            return "O " + hx(ep.telemetry(bytes.fromhex(op[1])))
        assert op[0] == "Q"
        return "Q %s %d %d %d %d %d %d %d" % (
            " ".join(str(c) for c in ep.decoder.counts), ep.nacks_sent, ep.duplicates,
            ep.last_error, ep.telemetry_seq, len(ep.history), int(ep.lead_zero), ep.last_rx_ms)


def both(host, lines):
    python = PythonSide()
    expected = [python.answer(line) for line in lines]
    out = host(lines)
    assert len(out) == len(expected)
    for index, (got, want) in enumerate(zip(out, expected)):
        assert got == want, (index, lines[index], got, want)
    return out


def command(name, seq, values=(), version=m.PROTOCOL_VERSION):
    spec = m.BY_NAME[name]
    return fr.encode_frame(m.COMMAND, seq, spec.msg_id, spec.pack(values), version)


def reply(name, seq, values):
    spec = m.BY_NAME[name]
    return fr.encode_frame(m.REPLY, seq, spec.msg_id, spec.pack(values))


def wire_frames(line):
    """The frames in an 'O hex' answer, and whether it starts with a 0x00."""
    data = b"" if line == "O -" else bytes.fromhex(line[2:])
    return fr.FrameDecoder().feed(data), data[:1] == b"\x00"


def test_endpoint_rules_with_a_stub_handler(host):
    move = command("MOVE", 5, (100, 150))
    bad_crc = bytearray(move)
    bad_crc[-3] ^= 0x01  # the trailer's t1: the header still decodes
    lines = ["P 0",
             "X 10 " + hx(b"\x00" + command("PING", 1)),   # 1 the first frame after boot: lead 0x00
             "X 11 " + hx(command("PING", 2)),             # 2 no lead now
             "X 11 " + hx(command("PING", 3)),             # 3
             "X 12 " + hx(move),                           # 4 executed (4th): ACK
             "X 13 " + hx(move),                           # 5 retransmit: the identical ACK, not run
             "X 14 " + hx(bytes(bad_crc)),                 # 6 advisory bad-CRC NACK, after a 0x00
             "X 15 " + hx(command("STOP", 6)),             # 7 no reply (the stub's STOP): nothing
             "X 16 " + hx(b"\x01\x02\x00"),                # 8 a short chunk: no answer, lead due
             "X 17 " + hx(command("GET_STATUS", 7)),       # 9 STATUS after a 0x00
             "X 18 " + hx(command("PING", 9, (), version=m.PROTOCOL_VERSION + 1)),
             # 10 another version: NACK *protocol version* in its version, after a 0x00
             "X 19 " + hx(command("HELLO", 8, (7,))),      # 11 VERSION
             "X 20 " + hx(move),                           # 12 HELLO forgot it: run again (8th)
             "X 21 " + hx(command("MOVE", 5, (9000, 150))),  # 13 same seq, new content: range NACK
             "Q"]
    out = both(host, lines)
    ack_move = reply("ACK", 5, (5,))
    assert out[1] == "O 00" + reply("ACK", 1, (2,)).hex()
    assert out[2] == "O " + reply("ACK", 2, (2,)).hex()
    assert out[4] == "O " + ack_move.hex()
    assert out[5] == out[4]
    (nack,), lead = wire_frames(out[6])
    assert lead and (nack.seq, nack.msg_id) == (5, m.BY_NAME["NACK"].msg_id) and nack.payload[:3] == bytes(
        [5, m.ERR_BAD_CRC, m.NO_DETAIL])
    assert out[7] == "O -" and out[8] == "O -"
    from tools.doc_protocol_examples import raw_frames
    assert out[10].startswith("O 00")
    (version_nack,) = raw_frames(bytes.fromhex(out[10][2:]))
    assert (version_nack.version, version_nack.seq, version_nack.msg_id) == (
        m.PROTOCOL_VERSION + 1, 9, m.BY_NAME["NACK"].msg_id)
    assert bytes(version_nack.payload[:3]) == bytes(
        [m.BY_NAME["PING"].msg_id, m.ERR_VERSION, m.PROTOCOL_VERSION])
    (status,), lead = wire_frames(out[9])
    assert lead and status.msg_id == m.BY_NAME["STATUS"].msg_id
    (version,), lead = wire_frames(out[11])
    assert not lead and version.payload == m.pack("VERSION", (m.PROTOCOL_VERSION, 0x12345678,
                                                              0x1F, 62, 7))
    assert out[12] == "O " + ack_move.hex()
    (nack,), lead = wire_frames(out[13])
    assert not lead and nack.payload[:3] == bytes([5, m.ERR_OUT_OF_RANGE, 0])
    q = [int(v) for v in out[14].split()[1:]]
    assert q[fr.REJECT_CRC] == 1 and q[fr.REJECT_SHORT] == 1 and q[fr.REJECT_VERSION] == 1
    assert q[10:12] == [3, 1]  # NACKs sent (bad CRC, version, range), duplicates re-answered
    assert q[14] == 3          # history after HELLO: HELLO, MOVE, MOVE


def test_the_cache_holds_the_last_four_and_telemetry_takes_the_lead_zero(host):
    frames = [command("PING", seq) for seq in range(6)]
    lines = ["P 100", "T " + hx(bytes(range(33))), "T " + hx(bytes(33))]
    lines += ["X %d %s" % (200 + i, hx(f)) for i, f in enumerate(frames)]
    lines += ["X 300 " + hx(frames[2]), "X 301 " + hx(frames[1]), "X 302 " + hx(frames[0]),
              "X 303 " + hx(b"\x55" * 70 + b"\x00"), "T " + hx(bytes([0xFF] * 33)), "Q"]
    out = both(host, lines)
    assert out[1].startswith("O 00") and not out[2].startswith("O 00")
    assert out[9] == out[5]    # seq 2: still cached, the same bytes
    assert out[11] == out[3]   # seq 0 was evicted, then seq 1 re-run: the same ACK bytes anyway
    assert out[13].startswith("O 00")  # after the oversize reject
    assert out[14].split()[12] == "1"  # duplicates: only seq 2


def random_script(rng, count):
    lines = ["P %d" % rng.randrange(1000)]
    now = 0
    recent = []
    for _ in range(count):
        now += rng.randrange(50)
        roll = rng.random()
        if roll < 0.05:
            lines.append("T " + hx(bytes(rng.randrange(256) for _ in range(33))))
            continue
        if roll < 0.08:
            lines.append("Q")
            continue
        if roll < 0.35 and recent:
            chunk = rng.choice(recent)  # retransmits, and the seq collisions of a new host
        elif roll < 0.45:
            chunk = command("HELLO", rng.randrange(8), (rng.randrange(0, 3),))
        elif roll < 0.5:
            chunk = command(rng.choice(("CLEAR", "GET_STATUS", "GET_GAINS", "STOP")), rng.randrange(8))
        else:
            chunk = random_stream(rng)
        if rng.random() < 0.3:
            chunk = damaged(rng, chunk) if chunk else chunk
        recent = (recent + [chunk])[-6:]
        cut = rng.randrange(len(chunk) + 1)
        for piece in (chunk[:cut], chunk[cut:]):
            lines.append("X %d %s" % (now, hx(piece)))
    lines.append("Q")
    return lines


def test_endpoint_matches_endpoint_py_on_random_streams(host):
    rng = random.Random(5)
    lines = []
    for _ in range(150):
        lines += random_script(rng, 60)
    out = both(host, lines)
    joined = "".join(line[2:] for line in out if line.startswith("O ") and line != "O -")
    assert len(joined) > 20000
    decoder = fr.FrameDecoder()
    ids, errors = set(), set()
    for f in decoder.feed(bytes.fromhex(joined)):
        assert f.kind in (m.REPLY, m.TELEMETRY)
        ids.add(f.msg_id)
        if f.msg_id == m.BY_NAME["NACK"].msg_id:
            errors.add(f.payload[1])
    # all decodes but the NACKs *protocol version*, sent in the other version
    assert decoder.rejects == decoder.counts[fr.REJECT_VERSION]
    # every reply, each advisory NACK and the stub's own NACKs were exercised
    assert ids == {s.msg_id for s in m.SPECS if s.kind != m.COMMAND} - {
        m.BY_NAME["PARAMS"].msg_id, m.BY_NAME["IDENTITY"].msg_id}
    assert errors == {m.ERR_BAD_CRC, m.ERR_BAD_LENGTH, m.ERR_UNKNOWN_ID, m.ERR_OUT_OF_RANGE,
                      m.ERR_BUSY}
    assert sum(int(line.split()[12]) for line in out if line.startswith("Q ")) > 50  # re-answered


def test_fuzz_a_million_chunks_without_a_sanitizer_finding(host):
    started = time.monotonic()
    out = host(["Z %d %d" % (FUZZ_SEED, FUZZ_CHUNKS)], timeout=600)
    elapsed = time.monotonic() - started
    assert out[0].startswith("Z OK chunks %d " % FUZZ_CHUNKS), out
    words = out[0].split()
    figures = dict(zip(words[2::2], (int(v) for v in words[3::2])))
    counts = [int(v) for v in out[1].split()[1:]]
    print("fuzz: %.1f s, %s, per result %s" % (elapsed, figures, dict(zip(fr.RESULT_NAMES, counts))))
    assert figures["frames"] > 10000 and figures["executed"] > 10000 and figures["nacks_out"] > 1000
    assert all(c > 0 for c in counts), counts  # every reject kind was reached


def test_avr_replay_is_bit_identical_and_reports_cycles(tmp_path):
    """The protocol core on a simulated ATmega328P (avr-g++ + simavr): the same
    decoded frames, counts, wire bytes and replies as shared/protocol, and a
    delimiter (the whole chunk check) within a few byte times at 115200 baud
    (1,389 cycles a byte at 16 MHz)."""
    for name in ("avr-g++", "avr-size", "simavr"):
        require_tool(name, "apt-get install gcc-avr avr-libc simavr")
    report_path = tmp_path / "avr_protocol.json"
    run = subprocess.run([sys.executable, str(REPO_ROOT / "tools" / "bench" / "avr_protocol.py"),
                          "--json", str(report_path)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    report = json.loads(report_path.read_text())
    assert report["replay_bit_identical"] is True
    assert report["frame_decode"]["n"] == report["stream_bytes"] > 1000
    assert report["frame_decode_plain_byte"]["max"] < 200
    assert report["frame_decode_delimiter"]["max"] < 4 * 1389
    assert report["core_ram_bytes"] < 600
