"""cflib-based link layer: one :class:`Vehicle` per Crazyflie (``udp://`` mock or ``radio://``).

Public API (stable; the GUI and the mission runner build on it):

* :class:`Vehicle` — ``connect(timeout)``, ``close()``, ``reconnect()``, ``state`` /
  ``state_changed`` (:class:`LinkState`), ``link_lost``, ``stats()`` (:class:`LinkStats`),
  ``telemetry`` (:class:`Telemetry`), ``params`` (:class:`ParamClient`), ``streamer``
  (:class:`SetpointStreamer`), ``arm()``, ``disarm()``, ``takeoff()``, ``go_to()``, ``land()``,
  ``stop_motors()``, ``emergency_stop()``, ``supervisor_state()``.
* Telemetry: ``vehicle.telemetry.subscribe(names, rate_hz) -> TelemetryStream`` with ``latest()``,
  ``wait_next()``, ``buffer`` (:class:`RingBuffer`), ``on_sample`` (:class:`Signal` of
  :class:`Sample`); ``vehicle.telemetry.plan(...)`` and :func:`link_budget` for the packets/s budget.
* Setpoints: :class:`PositionSetpoint`, :class:`AttitudeSetpoint`, :class:`StopSetpoint` (SI, NED).

Every signal is emitted on a link thread; subscribers must be thread-safe and must not block.
"""
from __future__ import annotations

from cfindi.link.events import Signal
from cfindi.link.params import ParamClient, ParamInfo
from cfindi.link.planner import LinkBudget, TelemetryPlan, link_budget, plan_blocks
from cfindi.link.ring import RingBuffer
from cfindi.link.setpoints import AttitudeSetpoint, PositionSetpoint, Setpoint, StopSetpoint
from cfindi.link.state import LinkState, LinkStats
from cfindi.link.streamer import SetpointStreamer, StreamStats
from cfindi.link.telemetry import Sample, Telemetry, TelemetryStream
from cfindi.link.vehicle import Vehicle, default_cache_dir

__all__ = [
    "AttitudeSetpoint", "LinkBudget", "LinkState", "LinkStats", "ParamClient", "ParamInfo",
    "PositionSetpoint", "RingBuffer", "Sample", "Setpoint", "SetpointStreamer", "Signal",
    "StopSetpoint", "StreamStats", "Telemetry", "TelemetryPlan", "TelemetryStream", "Vehicle",
    "default_cache_dir", "link_budget", "plan_blocks",
]
