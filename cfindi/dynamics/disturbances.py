"""Disturbance schedules -> the plant's disturbance vector (..., 10) at time t.

Layout (cfindi.dynamics.state): external force world NED [N] 0:3, external torque body FRD [N m]
3:6, extra mass at the CG [kg] 6, wind velocity world NED [m/s] 7:10. Drag acts on the
air-relative velocity v - wind; an extra mass changes the inertial and gravitational mass, not the
inertia about the CG (point mass at the CG).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cfindi.dynamics.state import NDIST
from cfindi.errors import ConfigError


@dataclass(frozen=True)
class Step:
    """A value (scalar or 3-vector) switched on at ``t_on`` and off at ``t_off`` [s]."""

    t_on: float
    t_off: float = float("inf")
    value: tuple[float, ...] | float = 0.0

    def active(self, t: float) -> bool:
        return self.t_on <= t < self.t_off


@dataclass(frozen=True)
class Gust:
    """A "1-cos" wind gust [m/s] (world NED): v = amp/2 (1 - cos(2 pi (t-t0)/duration))."""

    t_start: float
    duration: float
    amplitude: tuple[float, float, float]

    def velocity(self, t: float) -> np.ndarray:
        if not (self.t_start <= t <= self.t_start + self.duration):
            return np.zeros(3)
        ph = 2.0 * np.pi * (t - self.t_start) / self.duration
        return 0.5 * np.asarray(self.amplitude) * (1.0 - np.cos(ph))


@dataclass(frozen=True)
class Disturbance:
    """Time schedule of external disturbances; :meth:`at` gives the plant vector."""

    force: tuple[Step, ...] = ()        #: world-frame force steps [N]
    torque: tuple[Step, ...] = ()       #: body-frame torque steps [N m]
    mass: tuple[Step, ...] = ()         #: extra mass at the CG [kg]
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: constant wind, world NED [m/s]
    gusts: tuple[Gust, ...] = ()
    _events: tuple[float, ...] = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for s in (*self.force, *self.torque):
            if np.shape(s.value) != (3,):
                raise ConfigError(f"force/torque steps need a 3-vector value, got {s.value!r}")
        for s in self.mass:
            if np.ndim(s.value) != 0 or not np.isfinite(s.value):
                raise ConfigError(f"mass steps need a finite scalar value, got {s.value!r}")
        for g in self.gusts:
            if not g.duration > 0:
                raise ConfigError("gust duration must be > 0")

    @classmethod
    def mass_step(cls, mass: float, t_on: float, t_off: float = float("inf")) -> "Disturbance":
        """An extra ``mass`` [kg] attached at the CG at ``t_on`` and removed at ``t_off``."""
        return cls(mass=(Step(t_on, t_off, float(mass)),))

    def at(self, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """Disturbance vector (10,) at time ``t`` [s]."""
        d = np.zeros(NDIST) if out is None else out
        d[:] = 0.0
        for s in self.force:
            if s.active(t):
                d[0:3] += s.value
        for s in self.torque:
            if s.active(t):
                d[3:6] += s.value
        for s in self.mass:
            if s.active(t):
                d[6] += s.value
        d[7:10] = self.wind
        for g in self.gusts:
            d[7:10] += g.velocity(t)
        return d

    @property
    def is_static(self) -> bool:
        """True when the vector never changes with time (then the simulator evaluates it once)."""
        return not (self.force or self.torque or self.mass or self.gusts)


NO_DISTURBANCE = Disturbance()
