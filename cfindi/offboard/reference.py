"""Position reference generator shared by both flight modes (thread-safe, injected time).

The mission runner sets targets (``hold``, ``step_to``, ``ramp_to``, ``excite``); the flight
controller evaluates ``at(now)`` on the streamer thread. World NED [m], yaw [rad].
"""
from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class _Segment:
    t0: float
    p0: NDArray[np.float64]
    p1: NDArray[np.float64]
    duration: float  # 0 = step
    yaw: float
    offset: Callable[[float], NDArray[np.float64]] | None = None  # excitation added on top
    offset_end: float = 0.0


class ReferenceTrack:
    """Piecewise reference: a held point, a linear ramp, or a step, plus an optional excitation.

    ``speed_max`` [m/s]: no ramp moves the reference faster (a shorter ramp is stretched to
    ``distance / speed_max``, see :meth:`ramp_to`); the flight loop sets it to the safety
    config's ``speed_max``, the approach speed its predictive geofence is designed for. Steps
    (duration 0) are jumps: their speed is the controller's (the fence predicts their stop).
    """

    def __init__(self, pos: Vec3 = (0.0, 0.0, 0.0), yaw: float = 0.0,
                 speed_max: float = math.inf) -> None:
        if not speed_max > 0:
            raise ValueError(f"speed_max must be > 0 m/s, got {speed_max!r}")
        p = np.asarray(pos, float)
        self._lock = threading.Lock()
        self._seg = _Segment(0.0, p, p, 0.0, float(yaw))
        self.speed_max = float(speed_max)

    def at(self, now: float) -> tuple[NDArray[np.float64], float]:
        """Reference position (3,) [m NED] and yaw [rad] at ``now`` [s]."""
        s = self._seg
        if s.duration > 0 and now < s.t0 + s.duration:
            a = max(0.0, (now - s.t0) / s.duration)
            p = s.p0 + a * (s.p1 - s.p0)
        else:
            p = s.p1
        if s.offset is not None and now < s.offset_end:
            p = p + s.offset(now - s.t0)
        return p, s.yaw

    def target(self) -> NDArray[np.float64]:
        """Final point of the current segment (what criteria compare against)."""
        return self._seg.p1.copy()

    def hold(self, pos: Vec3, yaw: float | None = None, now: float = 0.0) -> None:
        """Hold ``pos`` from now on (a step if it differs from the current reference)."""
        self.ramp_to(pos, 0.0, now, yaw)

    def step_to(self, pos: Vec3, now: float, yaw: float | None = None) -> None:
        self.ramp_to(pos, 0.0, now, yaw)

    def ramp_to(self, pos: Vec3, duration: float, now: float, yaw: float | None = None) -> float:
        """Move linearly from the current reference to ``pos`` in ``duration`` [s] (0 = step).

        Returns the ramp's actual duration [s]: ``duration``, or ``distance / speed_max`` when
        the asked ramp would be faster than :attr:`speed_max` (a step stays a step)."""
        target = np.asarray(pos, float)
        with self._lock:
            cur, cyaw = self.at(now)
            dur = max(0.0, float(duration))
            if dur > 0.0:
                dur = max(dur, float(np.linalg.norm(target - cur)) / self.speed_max)
            self._seg = _Segment(now, cur, target, dur, cyaw if yaw is None else float(yaw))
        return dur

    def excite(self, axis: int, kind: str, amplitude: float, duration: float, now: float,
               f0: float = 0.2, f1: float = 2.0) -> None:
        """Add an identification excitation on ``axis`` (0..2) around the held point.

        ``doublet``: +A for T/4, -A for T/4, then 0; ``step``: +A for T/2; ``chirp``: A sin of a
        linear chirp from f0 to f1 [Hz] over ``duration``.
        """
        e = np.zeros(3)
        e[axis] = 1.0
        T = float(duration)

        def off(t: float) -> NDArray[np.float64]:
            if kind == "doublet":
                v = amplitude if t < T / 4 else (-amplitude if t < T / 2 else 0.0)
            elif kind == "step":
                v = amplitude if t < T / 2 else 0.0
            else:
                k = (f1 - f0) / T
                v = amplitude * math.sin(2 * math.pi * (f0 * t + 0.5 * k * t * t))
            return v * e

        with self._lock:
            cur, yaw = self.at(now)
            self._seg = _Segment(now, cur, cur, 0.0, yaw, off, now + T)
