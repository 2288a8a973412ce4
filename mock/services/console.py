"""Port 0, console (fw ``console.c``): text from the vehicle, <=30 ASCII bytes per packet."""
from __future__ import annotations

from collections.abc import Callable

from cfindi.mock.crtp import MAX_PAYLOAD, Port


class ConsoleService:
    """Buffers text and flushes a packet at each newline or when 30 bytes are buffered."""

    port = Port.CONSOLE

    def __init__(self, send: Callable[[int, int, bytes], None]) -> None:
        self._send = send
        self._buf = bytearray()

    def handle(self, ch: int, data: bytes, out) -> None:
        """The firmware ignores packets sent to the console port."""

    def write(self, text: str) -> None:
        """Queue ``text`` (non-ASCII replaced by '?', so no UTF-8 character is ever split)."""
        for b in text.encode("ascii", "replace"):
            self._buf.append(b)
            if b == 0x0A or len(self._buf) >= MAX_PAYLOAD:
                self._send(Port.CONSOLE, 0, bytes(self._buf))
                self._buf.clear()
