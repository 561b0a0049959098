"""The robot's end of the link: frames in, replies out, and nothing about robots.

It owns what makes a command exchange reliable (docs/protocol.md, §6):
  * the streaming decoder and its reject counters;
  * the retransmit cache: a command with the same seq, id and CRC as one of
    the last HISTORY gets the reply it got the first time, and is not
    handed on again;
  * advisory NACKs for a damaged command whose header survived (bad CRC,
    bad length, unknown id), so the host retransmits at once;
  * a command of another protocol version is NACKed *protocol version* in
    that version (version_nack), and only commands of ours feed the link
    watchdog (last_rx_ms);
  * the leading 0x00: the first frame after boot, and the first after a
    rejected chunk, come after one 0x00, so a frame of ours cut short ends
    there instead of swallowing the next one.
Each decoded command goes to handler.handle_command(spec, values, seq,
now_ms), which returns the reply frame (built with reply/ack/nack here);
handler.state is the state a NACK reports.
"""
from shared.protocol import frame as framing
from shared.protocol import messages as m

HISTORY = 4
LEAD_ZERO = b"\x00"

_REJECT_ERROR = {
    framing.REJECT_CRC: m.ERR_BAD_CRC,
    # REJECT_SHORT is absent on purpose: a chunk too short for a header has
    # no seq or id to answer (docs/protocol.md, section 6.3).
    framing.REJECT_LENGTH: m.ERR_BAD_LENGTH,
    framing.REJECT_UNKNOWN_ID: m.ERR_UNKNOWN_ID,
    framing.REJECT_KIND: m.ERR_UNKNOWN_ID,
}


class SentReply:
    """One retransmit-cache entry: the command's identity and our reply."""
    __slots__ = ("seq", "msg_id", "crc", "reply")

    def __init__(self, seq, msg_id, crc, reply):
        self.seq = seq
        self.msg_id = msg_id
        self.crc = crc
        self.reply = reply


class Endpoint:
    def __init__(self, handler, now_ms=0):
        self.handler = handler
        self.decoder = framing.FrameDecoder()
        self.encoder = framing.FrameEncoder()
        self.telemetry_spec = m.BY_NAME["TELEMETRY"]
        self.power_on(now_ms)

    def power_on(self, now_ms):
        """Everything a reset forgets."""
        self.decoder.reset()
        self.clear_counters()
        self.history = []   # SentReply, newest last
        self.lead_zero = True
        self.last_rx_ms = now_ms
        self.telemetry_seq = 0
        self.last_error = m.ERR_NONE

    def clear_counters(self):
        counts = self.decoder.counts
        for i in range(len(counts)):
            counts[i] = 0
        self.nacks_sent = 0
        self.duplicates = 0

    def forget_history(self):
        """After a HELLO: a new host's sequence numbers start afresh."""
        self.history = []

    def receive(self, data, now_ms):
        """Feeds received bytes; returns the bytes to send back. Bytes that
        complete no command allocate nothing (no list, no join): only a reply
        does, once per command."""
        out = b""
        decoder = self.decoder
        for byte in data:
            result = decoder.feed_byte(byte)
            if result == framing.EMPTY:
                continue
            reply = b""
            if result == framing.FRAME:
                if decoder.kind == m.COMMAND:
                    # Only a host's command feeds the link watchdog: the
                    # robot's own frames echoed back by a looped line, or
                    # frames of another protocol version, do not.
                    if decoder.version == m.PROTOCOL_VERSION:
                        self.last_rx_ms = now_ms
                    reply = self._command(now_ms)
            else:
                self.lead_zero = True  # the line is noisy: end any partial frame first
                if decoder.header_valid and decoder.kind == m.COMMAND:
                    if decoder.version != m.PROTOCOL_VERSION:
                        if result == framing.REJECT_VERSION:
                            reply = self.version_nack(decoder.seq, decoder.msg_id,
                                                      decoder.version)
                    elif result in _REJECT_ERROR:
                        reply = self.nack(decoder.seq, decoder.msg_id, _REJECT_ERROR[result])
            if reply:
                if self.lead_zero:
                    reply = LEAD_ZERO + reply
                    self.lead_zero = False
                out = reply if not out else out + reply
        return out

    def _command(self, now_ms):
        decoder = self.decoder
        seq = decoder.seq
        msg_id = decoder.msg_id
        crc = decoder.crc
        for entry in self.history:
            if entry.seq == seq and entry.msg_id == msg_id and entry.crc == crc:
                self.duplicates += 1
                return entry.reply
        spec = m.BY_ID[msg_id]
        values = spec.unpack(decoder.payload)
        reply = self.handler.handle_command(spec, values, seq, now_ms)
        self.history.append(SentReply(seq, msg_id, crc, reply))
        if len(self.history) > HISTORY:
            self.history.pop(0)
        return reply

    # -- frames out -----------------------------------------------------------
    def reply(self, seq, name, values, version=m.PROTOCOL_VERSION):
        spec = m.BY_NAME[name]
        return bytes(self.encoder.encode(m.REPLY, seq, spec.msg_id, spec.pack(values), version))

    def ack(self, seq, command_id):
        return self.reply(seq, "ACK", (command_id,))

    def nack(self, seq, command_id, error, detail=m.NO_DETAIL):
        self.nacks_sent += 1
        self.last_error = error
        return self.reply(seq, "NACK", (command_id, error, detail, self.handler.state))

    def version_nack(self, seq, command_id, host_version):
        """A command of another protocol version: NACK *protocol version*,
        detail = this robot's version, in the host's own version (NACK's id
        and layout are frozen), so an older or newer host can read it and
        say which side to update."""
        self.nacks_sent += 1
        self.last_error = m.ERR_VERSION
        return self.reply(seq, "NACK", (command_id, m.ERR_VERSION, m.PROTOCOL_VERSION,
                                        self.handler.state), host_version)

    def telemetry(self, payload):
        """A TELEMETRY frame of payload (a memoryview valid until the next
        encode: copy it before encoding again). Allocates nothing."""
        seq = self.telemetry_seq
        self.telemetry_seq = (seq + 1) & 0xFF
        lead = self.lead_zero
        self.lead_zero = False
        return self.encoder.encode(m.TELEMETRY, seq, self.telemetry_spec.msg_id, payload,
                                   m.PROTOCOL_VERSION, lead)
