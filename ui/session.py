"""A live connection as the GUI sees it: one ``cfindi.link.Vehicle`` wired to the bridge.

Glue only: every action is a `cfindi.link` call, every callback is forwarded through
:class:`cfindi.ui.bridge.LinkBridge`. Blocking calls (connect, subscribe, parameter writes) are made by
panels through :class:`cfindi.ui.tasks.TaskRunner`, never on the UI thread.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from cfindi.fw import link_names as N
from cfindi.link import LinkState, Vehicle
from cfindi.link.commands import SUPERVISOR_BITS
from cfindi.ui.bridge import LinkBridge

#: Variables the status bar and vehicle view need (one stream, 50 Hz).
STATUS_VARS: tuple[str, ...] = N.POS + N.RPY + (N.VBAT, "pm.state", "supervisor.info")
STATUS_RATE_HZ = 50.0


def scan(address: int | None = None) -> list[str]:
    """URIs cflib finds on every interface (radio and udp); blocking, call from a worker."""
    import cflib.crtp

    from cfindi.link.backend import init_drivers

    init_drivers()
    found = cflib.crtp.scan_interfaces(address) if address is not None else cflib.crtp.scan_interfaces()
    return [str(row[0]) for row in found]


def supervisor_flags(info: float | None) -> dict[str, bool]:
    """Decode the ``supervisor.info`` log bitfield with the link's bit table."""
    if info is None:
        return {}
    bits = int(info)
    return {name: bool(bits >> b & 1) for b, name in SUPERVISOR_BITS.items()}


class Session:
    """A connected vehicle plus its GUI subscriptions."""

    def __init__(self, uri: str, bridge: LinkBridge, **vehicle_kwargs: Any) -> None:
        self.uri = uri
        self.bridge = bridge
        self.vehicle = Vehicle(uri, **vehicle_kwargs)
        self.streams: list[Any] = []
        self.subscribed: set[str] = set()
        self.offboard: Any = None   #: running cfindi.offboard.FlightController, if any
        #: the flight in progress: a running mission runner or the flight panel's interactive
        #: cfindi.offboard.session.FlightSession (both have cancel() / emergency_stop())
        self.mission: Any = None
        bridge.forward(self.vehicle.state_changed,
                       lambda s: bridge.state_changed.emit(LinkState(s).value, ""))
        bridge.forward(self.vehicle.link_lost,
                       lambda reason: bridge.state_changed.emit(LinkState.LOST.value, str(reason)))

    def open(self, timeout: float = 5.0) -> Session:
        """Connect (blocking) and start the status stream and the console forwarding."""
        self.vehicle.connect(timeout)
        cf = self.vehicle.cf
        if cf is not None:
            self.bridge.forward(cf.console.receivedChar, self.bridge.console_text.emit)
        self.bridge.t0_host = None
        toc = self.log_names()
        self.subscribe([n for n in STATUS_VARS if n in toc], STATUS_RATE_HZ, name="status")
        return self

    def reconnect(self, timeout: float = 5.0) -> Session:
        """After a link loss: reconnect (bounded attempts), streams restart (blocking)."""
        self.vehicle.reconnect(timeout)
        cf = self.vehicle.cf
        if cf is not None:
            self.bridge.forward(cf.console.receivedChar, self.bridge.console_text.emit)
        return self

    @property
    def lost(self) -> bool:
        """True when the link was lost (reconnect possible)."""
        return self.vehicle.state == LinkState.LOST

    def subscribe(self, names: Sequence[str], rate_hz: float = 100.0, *, name: str | None = None) -> Any:
        """Stream ``names`` into the telemetry store (blocking; raises ConfigError/LinkTimeout)."""
        new = [n for n in dict.fromkeys(names) if n not in self.subscribed]
        if not new:
            return None
        stream = self.vehicle.telemetry.subscribe(new, rate_hz, name=name)
        self.bridge.forward(stream.on_sample, self.bridge.on_sample)
        self.streams.append(stream)
        self.subscribed.update(new)
        return stream

    def log_names(self) -> list[str]:
        """Every log variable of the connected vehicle's TOC."""
        return sorted(self.vehicle.telemetry.toc())

    def param_names(self) -> list[str]:
        """Every parameter of the connected vehicle's TOC."""
        return sorted(self.vehicle.params.toc())

    def close(self) -> None:
        """Stop offboard control and streams, close the link (blocking up to ~1.5 s)."""
        if self.offboard is not None:
            try:
                self.offboard.stop()
            finally:
                self.offboard = None
        self.bridge.detach_all()
        self.vehicle.close()
        self.streams.clear()
        self.subscribed.clear()
