"""CRTP codec: header byte, ports, channels and the packet value type.

One CRTP packet per UDP datagram: byte 0 = header (port<<4 | link bits<<2 | channel), then
0..30 payload bytes (crtp-protocol.md §0). Incoming link bits are masked off; outgoing
headers carry link bits 0 as the firmware does (``CRTP_HEADER(port, ch)``).
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

#: Maximum CRTP payload (fw ``CRTP_MAX_DATA_SIZE``).
MAX_PAYLOAD = 30


class Port(IntEnum):
    """CRTP ports (fw ``crtp.h`` CRTPPort)."""

    CONSOLE = 0
    PARAM = 2
    SETPOINT = 3
    MEM = 4
    LOG = 5
    LOCALIZATION = 6
    SETPOINT_GENERIC = 7
    SETPOINT_HL = 8
    SUPERVISOR = 9
    PLATFORM = 13
    LINK = 15


# errno values the firmware uses on the wire (newlib numbering, as cflib expects).
ENOENT = 2
EIO = 5
E2BIG = 7
ENOEXEC = 8
ENOMEM = 12
EACCES = 13
EEXIST = 17
EINVAL = 22


@dataclass(frozen=True, slots=True)
class Packet:
    """A decoded CRTP packet (``data`` is the payload after the header byte)."""

    port: int
    channel: int
    data: bytes

    def encode(self) -> bytes:
        """Datagram bytes with firmware-style header (link bits 0)."""
        return bytes(((self.port & 0x0F) << 4 | (self.channel & 0x03),)) + self.data[:MAX_PAYLOAD]


def header(port: int, channel: int) -> int:
    """Firmware header byte ``port<<4 | channel`` (link bits 0)."""
    return (port & 0x0F) << 4 | (channel & 0x03)


def decode(datagram: bytes) -> Packet | None:
    """Decode one datagram; None for an empty datagram. Link bits 3..2 are ignored.

    Payloads longer than 30 bytes are truncated to 30 (the radio cannot carry more).
    """
    if not datagram:
        return None
    h = datagram[0]
    return Packet(h >> 4, h & 0x03, bytes(datagram[1 : 1 + MAX_PAYLOAD]))


def is_null(datagram: bytes) -> bool:
    """True for the null packet (port 15, channel 3; fw ``CRTP_IS_NULL_PACKET``)."""
    return bool(datagram) and (datagram[0] & 0xF3) == 0xF3
