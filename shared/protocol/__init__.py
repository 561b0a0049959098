"""ALEX's Pi <-> Uno serial protocol: one definition, used by the host, the
twin and (through generated tables) the firmware.

    crc16.py       CRC-16/IBM-SDLC (the HDLC FCS), check 0x906E
    cobs.py        reference COBS encode/decode (whole buffers)
    messages.py    the message table: ids, kinds, payload layouts, ranges, error codes
    frame.py       frame encoder and the streaming, allocation-free decoder
    endpoint.py    the robot's end: retransmit cache, advisory NACKs, the leading 0x00;
                   it hands each command to a handler (shared/drive/robot.py)

The byte-exact specification is docs/protocol.md.
"""
