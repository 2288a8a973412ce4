"""Host-side flight control over the link: the thesis INDI outer loop (offboard) or position
setpoints for the firmware INDI (onboard), with limits and failsafes."""
from __future__ import annotations

from cfindi.offboard.controller import STATE_VARS, FlightController, LoopMetrics, decode_state
from cfindi.offboard.reference import ReferenceTrack
from cfindi.offboard.safety import Mode, SafetyConfig
from cfindi.offboard.session import FlightSession
from cfindi.offboard.thrust import ThrustMap, default_thrust_map, load_thrust_map

__all__ = ["FlightController", "FlightSession", "LoopMetrics", "Mode", "ReferenceTrack", "STATE_VARS",
           "SafetyConfig", "ThrustMap", "decode_state", "default_thrust_map", "load_thrust_map"]
