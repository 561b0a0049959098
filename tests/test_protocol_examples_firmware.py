"""docs/protocol.md's worked exchange (section 10), replayed on the firmware
ELF in simavr: the same command bytes get the same reply bytes from the Uno
as from shared/drive/robot.py, VERSION's build_id aside (the ELF's is its
commit). Together with test_protocol_docs.py, which checks that the page is
tools/doc_protocol_examples.py's output, every reply on the page is what
both robots send."""
from test_cosim import build_sketch
from host.sim.build import make_twin
from shared.protocol import frame as fr
from shared.protocol import messages as m
from tools.doc_protocol_examples import EXCHANGE, exchange, raw_frames

REPLY_WAIT_MS = 50


def test_the_firmware_sends_the_pages_replies():
    elf = build_sketch()
    twin = make_twin("flat", 0, firmware=elf)
    try:
        page = [frame for _, frame in exchange()]
        for index, (_, name, seq, values, version) in enumerate(EXCHANGE):
            spec = m.BY_NAME[name]
            twin.write(b"\x00" + fr.encode_frame(m.COMMAND, seq, spec.msg_id,
                                                 spec.pack(values), version))
            replies, received = [], b""
            for _ in range(REPLY_WAIT_MS):
                twin.run_ms(1)
                received += twin.read()
                whole = received.rfind(b"\x00") + 1      # complete frames only
                replies += [f for f in raw_frames(received[:whole]) if f.kind == m.REPLY]
                received = received[whole:]
                if replies:
                    break
            assert len(replies) == 1, name
            got, expected = replies[0], page[2 * index + 1]
            assert (got.version, got.kind, got.seq, got.msg_id) == (
                expected.version, expected.kind, expected.seq, expected.msg_id), name
            if name == "HELLO":   # all but build_id (payload bytes 1..4)
                assert got.payload[:1] + got.payload[5:] == \
                    bytes(expected.payload[:1]) + bytes(expected.payload[5:])
            else:
                assert bytes(got.payload) == bytes(expected.payload), name
    finally:
        twin.brain.close()
