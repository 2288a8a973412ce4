"""What the link parts (parameters, telemetry, setpoint streamer) need of the vehicle owning them.

:class:`~cfindi.link.vehicle.Vehicle` satisfies it; the parts import this protocol, not the
Vehicle, so the import graph runs one way: vehicle -> parts.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from cflib.crazyflie import Crazyflie


class CfOwner(Protocol):
    """Holder of one cflib ``Crazyflie`` link."""

    #: the connected cflib Crazyflie, or None when not connected
    cf: Crazyflie | None

    def require_cf(self) -> Crazyflie:
        """The connected Crazyflie (raises :class:`~cfindi.errors.LinkError` when not connected)."""
        ...
