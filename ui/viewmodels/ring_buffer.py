"""Fixed-capacity, thread-safe numpy ring buffer of time-stamped samples.

One producer (typically a cflib callback thread) appends; any thread may take a snapshot. The
snapshot is a chronologically ordered *copy*, so the UI never reads a half-written row.
"""
from __future__ import annotations

import threading

import numpy as np


class RingBuffer:
    """Ring of ``capacity`` rows ``(t, v0..v{width-1})``; oldest rows are overwritten.

    ``t`` is in seconds (any monotonic clock the producer chooses); values are float64.
    """

    def __init__(self, capacity: int, width: int = 1) -> None:
        if capacity < 1 or width < 1:
            raise ValueError(f"capacity and width must be >= 1 (got {capacity}, {width})")
        self._cap = int(capacity)
        self._width = int(width)
        self._t = np.zeros(self._cap)
        self._v = np.zeros((self._cap, self._width))
        self._head = 0          # next write index
        self._count = 0         # valid rows (<= capacity)
        self._total = 0         # rows ever appended (monotonic; used as a change counter)
        self._lock = threading.Lock()

    @property
    def capacity(self) -> int:
        """Maximum number of rows kept."""
        return self._cap

    @property
    def width(self) -> int:
        """Number of value columns per row."""
        return self._width

    @property
    def total(self) -> int:
        """Rows appended since creation (including overwritten ones)."""
        return self._total

    def __len__(self) -> int:
        return self._count

    def append(self, t: float, value: float | np.ndarray) -> None:
        """Append one row at time ``t`` [s]."""
        with self._lock:
            i = self._head
            self._t[i] = t
            self._v[i] = value
            self._head = (i + 1) % self._cap
            self._count = min(self._count + 1, self._cap)
            self._total += 1

    def extend(self, t: np.ndarray, values: np.ndarray) -> None:
        """Append ``n`` rows at once: ``t`` shape ``(n,)``, ``values`` shape ``(n,)`` or ``(n, width)``."""
        t = np.asarray(t, dtype=float).reshape(-1)
        v = np.asarray(values, dtype=float).reshape(len(t), -1)
        if v.shape[1] != self._width:
            raise ValueError(f"values have {v.shape[1]} columns, buffer has {self._width}")
        n = len(t)
        if n == 0:
            return
        if n > self._cap:  # only the newest rows survive anyway
            t, v = t[-self._cap:], v[-self._cap:]
        with self._lock:
            m = len(t)
            idx = (self._head + np.arange(m)) % self._cap
            self._t[idx] = t
            self._v[idx] = v
            self._head = (self._head + m) % self._cap
            self._count = min(self._count + m, self._cap)
            self._total += n

    def clear(self) -> None:
        """Drop every row (the change counter keeps counting)."""
        with self._lock:
            self._head = 0
            self._count = 0
            self._total += 1

    def snapshot(self, t_min: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(t, values)`` copies, oldest first, optionally only rows with ``t >= t_min``.

        ``values`` has shape ``(n, width)``.
        """
        with self._lock:
            n = self._count
            start = (self._head - n) % self._cap
            if start + n <= self._cap:
                t = self._t[start:start + n].copy()
                v = self._v[start:start + n].copy()
            else:
                k = self._cap - start
                t = np.concatenate((self._t[start:], self._t[:n - k]))
                v = np.concatenate((self._v[start:], self._v[:n - k]))
        if t_min is not None and n:
            i = int(np.searchsorted(t, t_min, side="left"))
            t, v = t[i:], v[i:]
        return t, v

    def latest(self) -> tuple[float, np.ndarray] | None:
        """Newest ``(t, values)`` row, or ``None`` when empty."""
        with self._lock:
            if self._count == 0:
                return None
            i = (self._head - 1) % self._cap
            return float(self._t[i]), self._v[i].copy()
