"""Lockstep messages between the ground station and a lockstep mock (docs/lockstep.md).

They travel on CRTP port 15 (link control) channel 2, the link *sink*: the firmware drops every
packet there (fw ``crtpservice.c`` linkSink), so a lockstep ack sent to a real Crazyflie is
harmless, and cflib passes packets on it to a header callback untouched.

Payload: ``b"LS"`` + kind (1 byte) + sim time u32 LE [ms since the mock's boot].

* ground -> mock ``Q`` (query): answer ``E`` with the current sim time, step nothing;
* ground -> mock ``A`` (ack, target ms): "I have acted on everything up to now: simulate up to
  ``target``" (idempotent: a target already reached is answered with ``E`` at once);
* mock -> ground ``B`` (begin, ms): sim time reached, sent *before* that instant's log data;
* mock -> ground ``E`` (end, ms): sent *after* that instant's log data (the period is complete).
"""
from __future__ import annotations

import struct

PORT = 15
CHANNEL = 2
MAGIC = b"LS"
QUERY, ACK, BEGIN, END = b"Q", b"A", b"B", b"E"
_KINDS = (QUERY, ACK, BEGIN, END)


def encode(kind: bytes, ms: int) -> bytes:
    """Payload of one message (``ms`` clipped to u32)."""
    return MAGIC + kind + struct.pack("<I", max(0, min(int(ms), 0xFFFFFFFF)))


def decode(payload: bytes) -> tuple[bytes, int] | None:
    """``(kind, ms)`` of a lockstep payload, None for anything else (e.g. cflib's sink data)."""
    if len(payload) != 7 or payload[:2] != MAGIC or payload[2:3] not in _KINDS:
        return None
    return payload[2:3], struct.unpack_from("<I", payload, 3)[0]
