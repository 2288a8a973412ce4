"""Closed-loop simulator: simulate() -> SimResult, scenarios, metrics."""
from __future__ import annotations

from cfindi.sim.result import ExitStatus, SimResult
from cfindi.sim.simulate import SimLimits, hold_reference, simulate

__all__ = ["ExitStatus", "SimLimits", "SimResult", "hold_reference", "simulate"]
