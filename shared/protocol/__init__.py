"""ALEX's Pi <-> Uno serial protocol: one definition, used by the host, the
stand-in peer and (through generated tables) the firmware.

    crc16.py       CRC-16/IBM-SDLC (the HDLC FCS), check 0x906E
    cobs.py        reference COBS encode/decode (whole buffers)
    messages.py    the message table: ids, kinds, payload layouts, ranges, error codes
    frame.py       frame encoder and the streaming, allocation-free decoder
    link_state.py  command semantics: dedupe, ACK/NACK, range checks, autopilot states
    ideal_drive.py a physics-free drive for the stand-in peer

The byte-exact specification is docs/protocol.md.
"""
