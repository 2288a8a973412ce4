"""Link backends chosen by URI, behind one interface (:class:`~cfindi.link.vehicle.Vehicle`).

``udp://HOST:PORT`` (the mock, or any CRTP-over-UDP peer) and ``radio://...`` / ``usb://...``
(a real Crazyflie through the Crazyradio / USB) all go through cflib's own drivers: the mock
exercises exactly the client code path a real vehicle uses. The URI is checked here so a typo
fails with a clear :class:`~cfindi.errors.LinkError` instead of cflib's generic message.
"""
from __future__ import annotations

import re
import threading

from cfindi.errors import LinkError

_DRIVERS_READY = threading.Lock()
_initialised = False

#: scheme -> (regex the URI must match, human description)
SCHEMES: dict[str, tuple[str, str]] = {
    "udp": (r"^udp://[^:/\s]+(:\d{1,5})?$", "udp://HOST[:PORT] (mock or CRTP-over-UDP)"),
    "radio": (r"^radio://\d+/\d{1,3}(/(250K|1M|2M))?(/[0-9A-Fa-f]{10})?(\?.*)?$",
              "radio://DONGLE/CHANNEL[/RATE[/ADDRESS]] (Crazyradio)"),
    "usb": (r"^usb://\d+$", "usb://N (Crazyflie over USB)"),
}


def scheme_of(uri: str) -> str:
    """Validated scheme of ``uri`` ("udp", "radio", "usb"); raises LinkError if unsupported."""
    scheme = uri.split("://", 1)[0] if "://" in uri else ""
    if scheme not in SCHEMES:
        known = ", ".join(d for _, d in SCHEMES.values())
        raise LinkError(f"unsupported link URI {uri!r}; use one of: {known}")
    pattern, desc = SCHEMES[scheme]
    if not re.match(pattern, uri):
        raise LinkError(f"malformed URI {uri!r}; expected {desc}")
    return scheme


def budget_kind(uri: str) -> str:
    """Which link budget applies (see :data:`cfindi.link.planner.DOWNLINK_BUDGET`)."""
    return "udp" if scheme_of(uri) == "udp" else "radio"


def init_drivers() -> None:
    """Initialise cflib's drivers once per process (thread-safe)."""
    global _initialised
    with _DRIVERS_READY:
        if not _initialised:
            import cflib.crtp

            cflib.crtp.init_drivers()
            from cfindi.link.cflib_compat import enlarge_udp_receive_buffer

            enlarge_udp_receive_buffer()  # bursts from the vehicle must not overflow its socket
            _initialised = True
