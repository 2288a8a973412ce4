"""Port 15, link control (fw ``crtpservice.c``): echo, source, sink, null."""
from __future__ import annotations

from cfindi.fw.toc import LINK_SOURCE_NAME
from cfindi.mock.crtp import MAX_PAYLOAD, Port
from cfindi.mock.services import Reply

ECHO, SOURCE, SINK, NULL = 0, 1, 2, 3


class LinkService:
    """Echo (latency pings, exact copy, delayed by crtpsrv.echoDelay ms as the firmware does),
    source ("Bitcraze Crazyflie" + NULs), sink (drop), null (any reply, for scanning)."""

    port = Port.LINK

    def __init__(self, echo_delay_ms=lambda: 0) -> None:
        self._echo_delay_ms = echo_delay_ms  # crtpsrv.echoDelay [ms]

    def handle(self, ch: int, data: bytes, out: Reply) -> None:
        if ch == ECHO:
            delay = self._echo_delay_ms()
            if delay and hasattr(out, "later"):
                out.later(delay / 1e3, Port.LINK, ECHO, data)
            else:
                out(Port.LINK, ECHO, data)
        elif ch == SOURCE:
            out(Port.LINK, SOURCE, LINK_SOURCE_NAME.ljust(MAX_PAYLOAD, b"\0"))
        elif ch == NULL:
            out(Port.LINK, NULL, b"")
        # SINK: dropped
