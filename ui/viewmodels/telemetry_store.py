"""Telemetry store: one :class:`RingBuffer` per firmware variable name.

Producers (link callbacks on cflib threads, the bench feeder, a log replay) call :meth:`push` /
:meth:`push_many`; views call :meth:`window` on their redraw timer. Nothing here knows Qt.
Variables are stored under the firmware's own names and units (e.g. ``stateEstimate.z`` in m,
``stateEstimate.roll`` in deg); conversions belong to ``cfindi.frames``.
"""
from __future__ import annotations

import threading
from collections.abc import Iterable, Mapping

import numpy as np

from cfindi.ui.viewmodels.ring_buffer import RingBuffer


class TelemetryStore:
    """Thread-safe map ``name -> RingBuffer`` with a shared time origin.

    ``seconds`` x ``rate_hz`` sizes each buffer (default 60 s at 100 Hz, the log-block maximum).
    """

    def __init__(self, seconds: float = 60.0, rate_hz: float = 100.0) -> None:
        self._capacity = max(int(seconds * rate_hz), 16)
        self._buffers: dict[str, RingBuffer] = {}
        self._lock = threading.Lock()
        self._t_last = float("-inf")

    @property
    def capacity(self) -> int:
        """Rows per variable."""
        return self._capacity

    def _buffer(self, name: str) -> RingBuffer:
        buf = self._buffers.get(name)
        if buf is None:
            with self._lock:
                buf = self._buffers.setdefault(name, RingBuffer(self._capacity))
        return buf

    def push(self, t: float, values: Mapping[str, float]) -> None:
        """Store one sample of each variable in ``values`` at time ``t`` [s]."""
        for name, value in values.items():
            self._buffer(name).append(t, float(value))
        if t > self._t_last:
            self._t_last = t

    def push_many(self, name: str, t: np.ndarray, values: np.ndarray) -> None:
        """Store a block of samples of one variable."""
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return
        self._buffer(name).extend(t, values)
        tl = float(t[-1])
        if tl > self._t_last:
            self._t_last = tl

    def names(self) -> list[str]:
        """Variables that have received at least one sample, sorted."""
        with self._lock:
            return sorted(self._buffers)

    def __contains__(self, name: str) -> bool:
        return name in self._buffers

    @property
    def t_last(self) -> float:
        """Time of the newest sample of any variable [s] (``-inf`` when empty)."""
        return self._t_last

    def version(self, name: str) -> int:
        """Change counter of one variable (0 if unknown) — a view redraws only when it moved."""
        buf = self._buffers.get(name)
        return buf.total if buf is not None else 0

    def window(self, name: str, seconds: float | None = None,
               t_end: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Samples of ``name`` in ``[t_end - seconds, t_end]`` as 1-D ``(t, y)`` copies."""
        buf = self._buffers.get(name)
        if buf is None:
            return np.empty(0), np.empty(0)
        end = self._t_last if t_end is None else t_end
        t, v = buf.snapshot(None if seconds is None else end - seconds)
        if t_end is not None and len(t):
            k = int(np.searchsorted(t, t_end, side="right"))
            t, v = t[:k], v[:k]
        return t, v[:, 0]

    def latest(self, name: str) -> float | None:
        """Newest value of ``name`` or ``None``."""
        buf = self._buffers.get(name)
        row = buf.latest() if buf is not None else None
        return None if row is None else float(row[1][0])

    def latest_many(self, names: Iterable[str]) -> dict[str, float]:
        """Newest value of every name that has one."""
        out: dict[str, float] = {}
        for n in names:
            v = self.latest(n)
            if v is not None:
                out[n] = v
        return out

    def value_at(self, name: str, t: float) -> float | None:
        """Value of the sample nearest to time ``t`` (for the cursor read-out), or ``None``."""
        ts, ys = self.window(name)
        if len(ts) == 0:
            return None
        i = int(np.clip(np.searchsorted(ts, t), 1, len(ts) - 1)) if len(ts) > 1 else 0
        if len(ts) > 1 and abs(ts[i - 1] - t) < abs(ts[i] - t):
            i -= 1
        return float(ys[i])

    def clear(self) -> None:
        """Forget every sample (e.g. on a new connection)."""
        with self._lock:
            self._buffers.clear()
            self._t_last = float("-inf")
