"""One simulated world shared by several mock vehicles: their true positions and separations.

Each vehicle's 1 kHz step (on its own server thread) reports its true position (NED [m]) with
:meth:`World.update`; the world keeps every vehicle's latest truth, each vehicle's nearest
neighbour distance, and the true minimum separation seen so far (with the pair and the sim time).
Vehicles do not collide physically (they pass through each other); the record says when they
would have. Positions are written under one lock, so a reader sees a consistent snapshot.

Across processes (groups of mocks in several processes, so N vehicles are not bound to one
interpreter's GIL): ``World(count, shm_name=NAME)`` keeps the positions in a named shared-memory
block (the first process creates it, ``create=False`` attaches). Each row has one writer (its
vehicle); a reader in another process may see a row in the middle of its update (an error of one
1 ms step of motion). The minimum-separation record is then per process (its own vehicles
against all); the overall minimum is the smallest of them.
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SeparationRecord:
    """True minimum separation so far: distance [m] of vehicles ``pair`` at sim time ``t`` [s]."""

    distance: float
    pair: tuple[int, int]
    t: float

    def to_dict(self) -> dict:
        return {"distance_m": self.distance, "pair": list(self.pair), "t_s": self.t}


class World:
    """Truth of ``count`` vehicles (index = instance number); thread-safe."""

    def __init__(self, count: int, *, shm_name: str | None = None, create: bool = True) -> None:
        if count < 1:
            raise ValueError("a world needs at least one vehicle")
        self.count = count
        self._shm = None
        if shm_name is None:
            self._pos = np.full((count, 3), np.nan)
        else:
            from multiprocessing import resource_tracker, shared_memory

            self._shm = shared_memory.SharedMemory(name=shm_name, create=create, size=count * 24)
            self._owner = create
            if not create:  # py < 3.13: an attaching process would unlink the block at its exit
                resource_tracker.unregister(self._shm._name, "shared_memory")
            self._pos = np.ndarray((count, 3), dtype=np.float64, buffer=self._shm.buf)
            if create:
                self._pos[:] = np.nan
        self._nearest = np.full(count, math.inf)
        self._lock = threading.Lock()
        self._min = SeparationRecord(math.inf, (-1, -1), math.nan)

    def place(self, index: int, pos_ned: np.ndarray) -> None:
        """Vehicle ``index`` exists at ``pos_ned`` [m] (its start; no separation is recorded)."""
        with self._lock:
            self._pos[index] = pos_ned

    def update(self, index: int, pos_ned: np.ndarray, t: float) -> float:
        """Vehicle ``index`` is at ``pos_ned`` [m] at sim time ``t`` [s]; returns its distance to
        the nearest other vehicle [m] (inf when alone or the others have not stepped yet)."""
        with self._lock:
            p = self._pos
            p[index] = pos_ned
            if self.count == 1:
                return math.inf
            d = np.sqrt(((p - p[index]) ** 2).sum(axis=1))
            d[index] = math.inf
            d[np.isnan(d)] = math.inf
            j = int(np.argmin(d))
            near = float(d[j])
            self._nearest[index] = near
            if near < self._min.distance:
                self._min = SeparationRecord(near, (min(index, j), max(index, j)), float(t))
            return near

    def positions(self) -> np.ndarray:
        """(count, 3) copy of the true positions NED [m] (NaN: not stepped yet)."""
        with self._lock:
            return self._pos.copy()

    def nearest(self, index: int) -> float:
        """Vehicle ``index``'s distance to its nearest neighbour at its last step [m]."""
        with self._lock:
            return float(self._nearest[index])

    @property
    def min_separation(self) -> SeparationRecord:
        with self._lock:
            return self._min

    def close(self) -> None:
        """Release the shared-memory block (the creating process also removes it)."""
        if self._shm is not None:
            self._pos = self._pos.copy()
            self._shm.close()
            if self._owner:
                self._shm.unlink()
            self._shm = None

    def reset_min(self) -> None:
        """Forget the minimum so far (e.g. after the vehicles were placed)."""
        with self._lock:
            self._min = SeparationRecord(math.inf, (-1, -1), math.nan)
