"""A large receive buffer for cflib's UDP link socket (the one patch of cflib for it).

cflib 0.1.34's ``UdpDriver.connect`` creates its socket with the OS default receive buffer
(Linux: net.core.rmem_default, 208 KiB ≈ 300 small datagrams). A burst from the vehicle — 1000
echo replies in cflib's own bandwidth system test, TOC and log bursts — overflows it while
cflib's receive thread waits for the GIL: measured 87.8 % of 1000 and 58.3 % of 5000
back-to-back echoes came back, 100 % of 5000 with this buffer. Over the radio nothing is lost
(the Crazyradio's send queue blocks the sender), so the UDP link should not lose them either.
:func:`install` wraps ``connect`` once so every cflib UDP socket of this process requests
:data:`RCVBUF_BYTES` (capped by net.core.rmem_max).
"""
from __future__ import annotations

import socket
import threading

RCVBUF_BYTES = 8 << 20  #: requested SO_RCVBUF [bytes]
_lock = threading.Lock()


def install() -> None:
    """Idempotent: cflib UDP links opened from now on get the large receive buffer."""
    from cflib.crtp.udpdriver import UdpDriver

    with _lock:
        if getattr(UdpDriver.connect, "_cfindi_rcvbuf", False):
            return
        original = UdpDriver.connect

        def connect(self, uri, *args, **kwargs):
            result = original(self, uri, *args, **kwargs)
            sock = getattr(self, "socket", None)
            if sock is not None:
                try:
                    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
                except OSError:  # pragma: no cover - the OS default then
                    pass
            return result

        connect._cfindi_rcvbuf = True  # type: ignore[attr-defined]
        UdpDriver.connect = connect


def receive_buffer_bytes(link) -> int | None:
    """SO_RCVBUF the kernel granted a cflib UDP link's socket (None: not a UDP link)."""
    sock = getattr(link, "socket", None)
    if not isinstance(sock, socket.socket):
        return None
    return sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
