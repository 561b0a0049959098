"""Golden vectors: fresh, true for CPython, and replayed by the real MicroPython."""
import importlib.util
import json

from conftest import REPO_ROOT, VECTORS_DIR, run_micropython
from shared.protocol import frame as fr
from shared.protocol import messages as m
from shared.protocol.cobs import cobs_encode
from shared.protocol.crc16 import crc16


def generator():
    path = REPO_ROOT / "tools" / "gen_protocol_vectors.py"
    spec = importlib.util.spec_from_file_location("gen_protocol_vectors", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def load(name):
    return json.loads((VECTORS_DIR / name).read_text())


def test_checked_in_vectors_are_not_stale():
    gen = generator()
    for name, data in gen.build().items():
        path = VECTORS_DIR / name
        assert path.exists(), "missing %s: run python tools/gen_protocol_vectors.py" % name
        assert path.read_text() == gen.render(data), (
            "%s is stale: run python tools/gen_protocol_vectors.py" % name)


def test_frame_vectors_cover_every_message_and_decode_back():
    data = load("protocol_frames.json")
    assert {v["name"] for v in data["frames"]} == {s.name for s in m.SPECS}
    for vector in data["frames"]:
        spec = m.BY_NAME[vector["name"]]
        frames = fr.FrameDecoder().feed(bytes.fromhex(vector["wire_hex"]))
        assert len(frames) == 1
        assert spec.unpack(frames[0].payload) == tuple(vector["values"][n] for n in spec.field_names)
    for sample in data["crc"]["samples"]:
        assert crc16(bytes.fromhex(sample["data_hex"])) == sample["crc"]
    for sample in data["cobs"]:
        assert cobs_encode(bytes.fromhex(sample["raw_hex"])).hex() == sample["cobs_hex"]


REPLAY = r"""
import json
from shared.protocol import frame as fr
from shared.protocol import messages as m
from shared.drive.robot import Robot
from binascii import unhexlify, hexlify

def hx(b):
    return hexlify(b).decode()

bad = 0
frames = json.load(open("tests/vectors/protocol_frames.json"))
for v in frames["frames"]:
    spec = m.BY_NAME[v["name"]]
    values = tuple(v["values"][n] for n in spec.field_names)
    wire = fr.encode_frame(v["kind"], v["seq"], v["msg_id"], spec.pack(values), v["version"])
    if hx(wire) != v["wire_hex"]:
        bad += 1
        print("encode mismatch", v["name"])
streams = json.load(open("tests/vectors/protocol_decoder.json"))
for s in streams["streams"]:
    d = fr.FrameDecoder()
    got = d.feed(unhexlify(s["stream_hex"]))
    names = streams["result_names"]
    for i in range(len(names)):
        if d.counts[i] != s["counts"][names[i]]:
            bad += 1
            print("count mismatch", s["name"], names[i])
    if [hx(bytes(f.payload)) for f in got] != [f["payload_hex"] for f in s["frames"]]:
        bad += 1
        print("frame mismatch", s["name"])
sem = json.load(open("tests/vectors/protocol_semantics.json"))
for script in sem["scripts"]:
    r = Robot(build_id=script["build_id"])
    for step in script["exchange"]:
        if hx(r.receive(unhexlify(step["send_hex"]), script["now_ms"])) != step["reply_hex"]:
            bad += 1
            print("reply mismatch", script["name"], step["command"])
print("replayed", len(frames["frames"]), len(streams["streams"]), len(sem["scripts"]), "bad", bad)
"""


def test_micropython_replays_every_vector_bit_identically(micropython):
    result = run_micropython(micropython, REPLAY)
    assert result.returncode == 0, result.stdout + result.stderr
    frames = load("protocol_frames.json")["frames"]
    scripts = load("protocol_semantics.json")["scripts"]
    assert "replayed %d 12 %d bad 0" % (len(frames), len(scripts)) in result.stdout, result.stdout
