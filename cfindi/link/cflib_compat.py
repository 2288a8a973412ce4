"""Every patch of cflib internals, in one place, for the one cflib release it was verified on.

cfindi pins ``cflib==0.1.34`` (pyproject.toml). The functions below reach past cflib's public
API; each names the private attribute it touches and why. The version is checked when this module
is imported: another cflib release raises :class:`~cfindi.errors.LinkError` naming the patches
that are unverified there, unless ``CFINDI_CFLIB_UNCHECKED=1`` is set (then a warning is logged
and each patch still checks that the attribute it needs exists, raising a clear error if not).

Patches (all verified against cflib 0.1.34):

* :func:`defer_link_errors` wraps ``Crazyflie._link_error_cb`` (the handler ``open_link()``
  passes to the driver) so it never runs under ``Crazyflie.send_packet``'s lock.
* :func:`release_param_fetchers` calls ``_ExtendedTypeFetcher._close()`` of an abandoned link
  (cflib/crazyflie/param.py starts that thread during the param TOC download).
* :func:`silence_commander` replaces ``cf.commander.send_setpoint`` on one instance, so closing a
  discarded link does not send cflib's closing zero setpoint.
* :func:`enlarge_udp_receive_buffer` wraps ``UdpDriver.connect`` so every cflib UDP socket asks
  for :data:`UDP_RCVBUF_BYTES`: cflib creates it with the OS default (Linux
  ``net.core.rmem_default``, 208 KiB, ~300 small datagrams), and a burst from the vehicle — 1000
  echo replies in cflib's own bandwidth system test, TOC and log bursts — overflowed it while
  cflib's receive thread waited for the GIL (measured: 87.8 % of 1000 and 58.3 % of 5000
  back-to-back echoes came back; 100 % of 5000 with the large buffer). Over the radio nothing is
  lost (the Crazyradio's send queue blocks the sender), so the UDP link must not lose them either.
* :func:`wake_udp_threads_for_close` stops ``Crazyflie.incoming`` (``_IncomingPacketHandler``)
  and wakes it through the driver's ``in_queue``, and sets ``_UdpReceiveThread._sp`` and sends
  a link echo whose reply wakes that thread, before ``close_link()``: cflib's close joins both
  threads, which block in 1 s receive timeouts (``in_queue.get(True, 1)``,
  ``socket.settimeout(1.0)``), so closing an idle UDP link took 1-2 s (measured 1.0 s per close against the mock; ~2.1 s in the GUI tests'
  teardown) of pure waiting.
"""
from __future__ import annotations

import importlib.metadata
import logging
import os
import socket
import threading
from typing import Any

from cfindi.errors import LinkError

_log = logging.getLogger(__name__)

#: the cflib release every patch below was verified against (pyproject.toml pins it)
SUPPORTED_CFLIB = "0.1.34"
#: the patches of this module, shown when the installed cflib is another release
PATCHES = (
    "defer_link_errors: Crazyflie._link_error_cb",
    "release_param_fetchers: cflib.crazyflie.param._ExtendedTypeFetcher._close()",
    "silence_commander: Commander.send_setpoint on one instance",
    "enlarge_udp_receive_buffer: cflib.crtp.udpdriver.UdpDriver.connect (its .socket)",
    "wake_udp_threads_for_close: Crazyflie.incoming, UdpDriver.in_queue, _UdpReceiveThread._sp",
)
#: CRTP header of a link echo (port 15, channel 0, cflib's link bits 3 << 2)
_LINK_ECHO_HEADER = 0xF0 | 3 << 2
UDP_RCVBUF_BYTES = 8 << 20  #: SO_RCVBUF requested for cflib's UDP sockets [bytes]


def installed_cflib_version() -> str:
    """Version string of the installed cflib distribution ("" when not installed)."""
    try:
        return importlib.metadata.version("cflib")
    except importlib.metadata.PackageNotFoundError:
        return ""


def check_cflib_version(version: str | None = None, *, unchecked: bool | None = None) -> None:
    """Raise :class:`LinkError` unless ``version`` (default: installed) is :data:`SUPPORTED_CFLIB`.

    ``unchecked`` (default: ``$CFINDI_CFLIB_UNCHECKED == "1"``) logs a warning instead of raising.
    """
    version = installed_cflib_version() if version is None else version
    if version == SUPPORTED_CFLIB:
        return
    if unchecked is None:
        unchecked = os.environ.get("CFINDI_CFLIB_UNCHECKED") == "1"
    msg = (f"cflib {version or '(not installed)'} is not supported: cfindi is verified on cflib "
           f"{SUPPORTED_CFLIB} only; unverified patches of cflib internals: {'; '.join(PATCHES)}. "
           f"Install cflib=={SUPPORTED_CFLIB}, or set CFINDI_CFLIB_UNCHECKED=1 to try anyway.")
    if unchecked:
        _log.warning(msg)
        return
    raise LinkError(msg)


def _require(obj: Any, attr: str, patch: str) -> Any:
    if not hasattr(obj, attr):
        raise LinkError(f"cflib {installed_cflib_version()} has no {type(obj).__name__}.{attr}: "
                        f"patch {patch!r} needs cflib {SUPPORTED_CFLIB}")
    return getattr(obj, attr)


def release_param_fetchers(cf: Any) -> None:
    """End cflib's param extended-type fetcher of an abandoned link.

    cflib 0.1.34 starts a ``_ExtendedTypeFetcher`` thread during the param TOC download; if the
    link dies mid-fetch it waits for a reply forever (UDP never retransmits), keeping the dead
    Crazyflie alive. Its own ``_close()`` is the way out of that wait.
    """
    for t in threading.enumerate():
        if type(t).__name__ == "_ExtendedTypeFetcher" and getattr(t, "_cf", None) is cf:
            try:
                t._close()  # noqa: SLF001 - cflib has no public handle for this thread
            except Exception as exc:  # noqa: BLE001
                _log.debug("extended-type fetcher close: %s", exc)


def defer_link_errors(cf: Any) -> None:
    """Run cflib's link-error handler on its own thread, once per link.

    cflib 0.1.34 calls it inside ``Crazyflie.send_packet`` with the send lock held when a send
    fails (the peer is gone: UDP port unreachable); the handler fires ``disconnected``, whose
    ``link_statistics.stop()`` joins the ping thread — which waits for that same send lock: any
    send on a dead link (a log-block delete, a setpoint) deadlocked the sending thread. Deferred,
    the send returns and the handler runs unchanged (close the driver, connection_lost/failed).
    Later errors of a link already being handled are dropped (its receive thread repeats them
    until the handler stops it).
    """
    handler = _require(cf, "_link_error_cb", "defer_link_errors")
    seen_lock, run_lock = threading.Lock(), threading.Lock()
    handled: list[Any] = []  # the driver whose error is (being) handled

    def deferred(errmsg: str) -> None:
        link = cf.link
        with seen_lock:
            if handled and handled[0] is link:
                return
            handled[:] = [link]

        def run() -> None:
            with run_lock:  # one handler at a time (a later link's error waits for this one)
                if cf.link is link:  # not already closed by close_link()
                    handler(errmsg)

        threading.Thread(target=run, name="cfindi-cflib-link-error", daemon=True).start()

    cf._link_error_cb = deferred  # noqa: SLF001


def silence_commander(cf: Any) -> None:
    """Make ``cf.commander.send_setpoint`` a no-op on this instance (a discarded link's
    ``close_link()`` must not send cflib's closing zero setpoint)."""
    _require(cf.commander, "send_setpoint", "silence_commander")
    cf.commander.send_setpoint = lambda *a, **k: None


check_cflib_version()


_udp_lock = threading.Lock()


def enlarge_udp_receive_buffer() -> None:
    """Idempotent: cflib UDP links opened from now on request :data:`UDP_RCVBUF_BYTES` of
    receive buffer (the kernel caps it at net.core.rmem_max)."""
    from cflib.crtp.udpdriver import UdpDriver

    with _udp_lock:
        original = _require(UdpDriver, "connect", PATCHES[3])
        if getattr(original, "_cfindi_rcvbuf", False):
            return

        def connect(self, uri, *args, **kwargs):
            result = original(self, uri, *args, **kwargs)
            sock = getattr(self, "socket", None)
            if isinstance(sock, socket.socket):
                try:
                    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RCVBUF_BYTES)
                except OSError as exc:  # pragma: no cover - the OS default then
                    _log.warning("cflib UDP socket keeps the default receive buffer: %s", exc)
            return result

        connect._cfindi_rcvbuf = True  # type: ignore[attr-defined]
        UdpDriver.connect = connect


def receive_buffer_bytes(link: Any) -> int | None:
    """SO_RCVBUF the kernel granted a cflib UDP link's socket (None: not a UDP link)."""
    sock = getattr(link, "socket", None)
    if not isinstance(sock, socket.socket):
        return None
    return sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)


def wake_udp_threads_for_close(cf: Any) -> None:
    """Before ``cf.close_link()`` of a UDP link: end cflib's two receive waits now instead of at
    their 1 s timeouts (see the module docstring). Packets still queued are handled first; the
    link's send side stays open (cflib's closing zero setpoint still goes out). No-op for other
    drivers."""
    from cflib.crtp.crtpstack import CRTPPacket
    from cflib.crtp.udpdriver import UdpDriver

    link = getattr(cf, "link", None)
    if not isinstance(link, UdpDriver):
        return
    incoming = getattr(cf, "incoming", None)
    queue = getattr(link, "in_queue", None)
    if incoming is not None and queue is not None and incoming.is_alive():
        incoming.stop()  # its loop checks the stop event after every packet...
        queue.put(None)  # ...and a None packet is skipped: it wakes, checks, ends
    thread = getattr(link, "_thread", None)
    if thread is not None and hasattr(thread, "_sp") and getattr(link, "socket", None) is not None:
        # its loop checks the stop flag after every datagram; the reply to a link echo (port 15
        # channel 0; the firmware's and the mock's link service answer it at once) is one.
        # (shutdown(SHUT_RD) does not wake a blocked recv() on every kernel: not on this VM's.)
        # No reply (a vanished peer): the 1 s timeout, as without this patch.
        thread._sp = True  # noqa: SLF001
        link.send_packet(CRTPPacket(header=_LINK_ECHO_HEADER, data=b"cfindi-close"))
