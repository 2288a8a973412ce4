"""Quadrotor plant: state layout, dynamics, actuators, disturbances, sensors (batched, numba)."""
from __future__ import annotations
