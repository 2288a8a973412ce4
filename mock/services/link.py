"""Port 15, link control (fw ``crtpservice.c``): echo, source, sink, null."""
from __future__ import annotations

from cfindi.fw.toc import LINK_SOURCE_NAME
from mock.crtp import MAX_PAYLOAD, Port
from mock.services import Reply

ECHO, SOURCE, SINK, NULL = 0, 1, 2, 3


class LinkService:
    """Echo (latency pings, exact copy), source ("Bitcraze Crazyflie" + NULs), sink (drop)."""

    port = Port.LINK

    def __init__(self, on_source: callable | None = None) -> None:
        self._on_source = on_source

    def handle(self, ch: int, data: bytes, out: Reply) -> None:
        if ch == ECHO:
            out(Port.LINK, ECHO, data)
        elif ch == SOURCE:
            out(Port.LINK, SOURCE, LINK_SOURCE_NAME.ljust(MAX_PAYLOAD, b"\0"))
            if self._on_source is not None:
                self._on_source()
        elif ch == NULL:
            out(Port.LINK, NULL, b"")
        # SINK: dropped
