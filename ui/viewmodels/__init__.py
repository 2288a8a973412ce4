"""Pure-Python view models (no Qt imports): ring buffers, telemetry store, view state.

Everything here is unit-testable without a display and safe to feed from cflib threads.
"""
from __future__ import annotations

from cfindi.ui.viewmodels.ring_buffer import RingBuffer
from cfindi.ui.viewmodels.telemetry_store import TelemetryStore

__all__ = ["RingBuffer", "TelemetryStore"]
