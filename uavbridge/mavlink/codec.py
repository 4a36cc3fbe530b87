"""Encoding: pymavlink's generated classes, plus a cached fast path for the hot streams.

``pack`` is the general path (any message, signing included) and advances the sender's
sequence number (pymavlink only does that inside ``MAVLink.send``, which we don't use:
we own the transport). ``FastFrame`` builds unsigned MAVLink 2 frames of one message type
with a precompiled payload struct and the C CRC: ~4× cheaper than ``msg.pack`` and
byte-identical except that trailing zero bytes are not truncated (allowed by the spec).
"""

from __future__ import annotations

import struct

from fastcrc import crc16

_HDR = struct.Struct("<BBBBBBBHB")


def pack(codec, msg) -> bytes:
    buf = msg.pack(codec)
    codec.seq = (codec.seq + 1) & 0xFF
    return buf


class FastFrame:
    def __init__(self, cls) -> None:
        self.msgid = cls.id
        self.payload = cls.unpacker  # wire-order struct of the payload
        self.plen = cls.unpacker.size
        self.extra = bytes((cls.crc_extra,))
        assert cls.ordered_fieldnames == cls.fieldnames, cls  # callers pass fields in order

    def frame(self, codec, *fields) -> bytes:
        seq = codec.seq
        codec.seq = (seq + 1) & 0xFF
        body = _HDR.pack(0xFD, self.plen, 0, 0, seq, codec.srcSystem, codec.srcComponent,
                         self.msgid & 0xFFFF, self.msgid >> 16) + self.payload.pack(*fields)
        crc = crc16.mcrf4xx(body[1:] + self.extra, 0xFFFF)
        return body + struct.pack("<H", crc)
