"""Setpoints the streamer sends, in SI / NED / FRD (converted to cflib's units in cfindi.frames).

* :class:`PositionSetpoint` -> generic setpoint type 7 (``send_position_setpoint``): the onboard
  outer loop (firmware INDI with ``ctrlINDI.outerLoopActive = 1``) tracks it.
* :class:`AttitudeSetpoint` -> legacy RPYT (``send_setpoint``): the onboard inner loop tracks the
  attitude, the thrust command goes straight to the mixer (offboard mode).
* :class:`StopSetpoint` -> generic type 0: motors off.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PositionSetpoint:
    """Absolute position [m] in world NED and heading ``yaw`` [rad] (NED, + clockwise from above)."""

    pos: tuple[float, float, float]
    yaw: float = 0.0

    def __post_init__(self) -> None:
        if len(self.pos) != 3 or not np.all(np.isfinite(self.pos)) or not np.isfinite(self.yaw):
            raise ValueError(f"position setpoint must be 3 finite numbers and a finite yaw: {self}")


@dataclass(frozen=True)
class AttitudeSetpoint:
    """Roll, pitch [rad] (FRD Euler, + right wing down / nose up), yaw rate [rad/s] (NED, + CW),
    collective thrust command ``thrust_cmd`` in motor units (0..60000; <1000 means 0)."""

    roll: float
    pitch: float
    yaw_rate: float
    thrust_cmd: int

    def __post_init__(self) -> None:
        if not np.all(np.isfinite([self.roll, self.pitch, self.yaw_rate])):
            raise ValueError(f"attitude setpoint must be finite: {self}")
        if not 0 <= int(self.thrust_cmd) <= 0xFFFF:
            raise ValueError(f"thrust command {self.thrust_cmd} outside 0..65535")


@dataclass(frozen=True)
class StopSetpoint:
    """Motors off (generic setpoint type 0)."""


Setpoint = PositionSetpoint | AttitudeSetpoint | StopSetpoint
