"""Link states and link statistics."""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class LinkState(str, Enum):
    """Life cycle of a :class:`~cfindi.link.vehicle.Vehicle` link."""

    DISCONNECTED = "disconnected"
    CONNECTING = "connecting"
    CONNECTED = "connected"  #: TOCs downloaded and every parameter value received (ready)
    LOST = "lost"  #: the link died (no packet within the loss timeout, or a driver error)
    CLOSED = "closed"  #: closed by the user


@dataclass(frozen=True)
class LinkStats:
    """Link statistics (cflib where it provides them; packet counts from our own hooks).

    Attributes:
        rx_packets, tx_packets: packets since connect.
        rx_rate_hz, tx_rate_hz: over the last second [packets/s].
        last_rx_age_s: time since the last received packet [s].
        latency_p95_ms: cflib's echo-ping round trip, 95th percentile [ms] (NaN before the first).
        link_quality: cflib radio link quality 0..100 (None on udp://, where cflib gives none).
        connect_time_s: duration of the last successful connect [s].
    """

    uri: str
    state: LinkState
    rx_packets: int
    tx_packets: int
    rx_rate_hz: float
    tx_rate_hz: float
    last_rx_age_s: float
    latency_p95_ms: float
    link_quality: float | None
    connect_time_s: float
    losses: int

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["state"] = self.state.value
        return d
