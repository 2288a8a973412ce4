"""Bounded numpy ring buffer for time-stamped telemetry (one writer, many readers)."""
from __future__ import annotations

import threading

import numpy as np
from numpy.typing import NDArray


class RingBuffer:
    """Fixed-capacity buffer of rows ``(t_cf, t_host, v_0 .. v_{n-1})``, oldest overwritten.

    Args:
        capacity: maximum number of rows kept (memory is allocated once).
        columns: names of the value columns (firmware variable names).
    """

    def __init__(self, capacity: int, columns: list[str] | tuple[str, ...]) -> None:
        if capacity < 1:
            raise ValueError("capacity must be >= 1")
        self.columns: tuple[str, ...] = tuple(columns)
        self.capacity = int(capacity)
        self._data = np.full((self.capacity, 2 + len(self.columns)), np.nan)
        self._n = 0  # rows written in total
        self._lock = threading.Lock()

    def append(self, t_cf: float, t_host: float, values: NDArray[np.float64] | list[float]) -> None:
        """Append one row; ``t_cf`` is the Crazyflie time [s], ``t_host`` host monotonic [s]."""
        with self._lock:
            row = self._data[self._n % self.capacity]
            row[0] = t_cf
            row[1] = t_host
            row[2:] = values
            self._n += 1

    def __len__(self) -> int:
        return min(self._n, self.capacity)

    @property
    def total(self) -> int:
        """Rows appended since creation (including overwritten ones)."""
        return self._n

    def snapshot(self, last: int | None = None) -> NDArray[np.float64]:
        """Copy of the newest ``last`` rows (all if None), oldest first, shape (k, 2 + n)."""
        with self._lock:
            n = min(self._n, self.capacity)
            k = n if last is None else max(0, min(int(last), n))
            if k == 0:
                return np.empty((0, self._data.shape[1]))
            end = self._n % self.capacity
            idx = (np.arange(end - k, end)) % self.capacity
            return self._data[idx].copy()

    def latest(self) -> NDArray[np.float64] | None:
        """Copy of the newest row, or None when empty."""
        with self._lock:
            if self._n == 0:
                return None
            return self._data[(self._n - 1) % self.capacity].copy()

    def column(self, name: str, last: int | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(t_cf, values)`` of one column, oldest first."""
        snap = self.snapshot(last)
        j = self.columns.index(name)
        return snap[:, 0], snap[:, 2 + j]
