"""Identification manoeuvres: a reusable reference generator (attitude mode) for the simulator,
the mock and mission steps.

A manoeuvre is a sequence of segments in the inner-loop attitude mode of
:mod:`cfindi.control.base` (``MODE_ATTITUDE``: roll, pitch, yaw [rad] and collective thrust [N]):

* ``hover``: level, thrust = hover thrust;
* ``doublet`` on roll/pitch/yaw: +A, −A, 0 with ``hold`` each (symmetric: no net velocity);
* ``chirp`` on roll/pitch/yaw: A·sin of a linear sweep f0 -> f1 [Hz];
* ``thrust_steps``: hover·(1 + s), (1 − s), 1, (1 − s), (1 + s), 1, each held ``hold`` s (no net
  vertical velocity or displacement per period), clean steps for eq 3.11 and excitation for
  eq 3.17.

Safe limits are checked when the manoeuvre is built (ConfigError): tilt ≤ ``max_tilt_deg``
(default 10°, the firmware's pq_clamping), thrust within [0.6, 1.4]·hover and below
``max_thrust``, yaw ≤ 30°. ``reference(t)`` returns rows (n, N_REF) for ``simulate()``;
``events()`` gives the segment boundaries for the log sidecar.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cfindi.control.base import MODE_ATTITUDE, N_REF, R_MODE, R_PITCH, R_ROLL, R_THRUST, R_YAW
from cfindi.errors import ConfigError

_AXIS_COL = {"roll": R_ROLL, "pitch": R_PITCH, "yaw": R_YAW}


@dataclass(frozen=True)
class Segment:
    """One piece of a manoeuvre; ``kind`` hover | doublet | chirp | thrust_steps."""

    kind: str
    duration: float
    axis: str = ""
    amplitude: float = 0.0      #: rad (attitude) or fraction of hover thrust (thrust_steps)
    hold: float = 0.3           #: s per level (doublet, thrust_steps)
    f0: float = 0.5             #: Hz (chirp)
    f1: float = 5.0             #: Hz (chirp)
    repeat: int = 1


@dataclass
class Manoeuvre:
    """A sequence of segments flown at hover thrust ``hover_thrust`` [N] (attitude mode)."""

    hover_thrust: float
    segments: list[Segment]
    max_tilt_deg: float = 10.0
    max_thrust: float = float("inf")
    position: tuple[float, float, float] = (0.0, 0.0, -1.0)
    starts: list[float] = field(init=False)

    def __post_init__(self) -> None:
        if not (self.hover_thrust > 0 and np.isfinite(self.hover_thrust)):
            raise ConfigError(f"hover thrust must be > 0 N, got {self.hover_thrust}")
        t, self.starts = 0.0, []
        for s in self.segments:
            if s.kind not in ("hover", "doublet", "chirp", "thrust_steps"):
                raise ConfigError(f"unknown manoeuvre segment {s.kind!r}")
            if s.kind in ("doublet", "chirp") and s.axis not in _AXIS_COL:
                raise ConfigError(f"segment {s.kind} needs axis roll|pitch|yaw, got {s.axis!r}")
            if s.kind in ("doublet", "chirp"):
                lim = np.radians(30.0 if s.axis == "yaw" else self.max_tilt_deg)
                if abs(s.amplitude) > lim:
                    raise ConfigError(f"{s.axis} amplitude {np.degrees(s.amplitude):.1f}° exceeds "
                                      f"the safe limit {np.degrees(lim):.1f}°")
            if s.kind == "thrust_steps":
                hi = self.hover_thrust * (1 + abs(s.amplitude))
                if abs(s.amplitude) > 0.4 or hi > self.max_thrust:
                    raise ConfigError(f"thrust step ±{100 * s.amplitude:.0f} % of hover exceeds "
                                      f"the safe limits (±40 %, max {self.max_thrust:.3f} N)")
            if s.duration <= 0:
                raise ConfigError("segment durations must be > 0")
            self.starts.append(t)
            t += s.duration

    @property
    def duration(self) -> float:
        """Total duration [s]."""
        return float(sum(s.duration for s in self.segments))

    def reference(self, t: np.ndarray) -> np.ndarray:
        """Reference rows (n, N_REF) at times ``t`` [s] (cfindi.control.base layout)."""
        t = np.asarray(t, dtype=float)
        ref = np.zeros((t.size, N_REF))
        ref[:, 0:3] = self.position
        ref[:, R_MODE] = MODE_ATTITUDE
        ref[:, R_THRUST] = self.hover_thrust
        for s, t0 in zip(self.segments, self.starts):
            sel = (t >= t0) & (t < t0 + s.duration)
            tau = t[sel] - t0
            if s.kind == "doublet":
                ph = np.floor(tau / s.hold).astype(int) % 3
                ref[sel, _AXIS_COL[s.axis]] = np.choose(ph, [s.amplitude, -s.amplitude, 0.0])
            elif s.kind == "chirp":
                k = (s.f1 - s.f0) / s.duration
                ramp = np.clip(np.minimum(tau, s.duration - tau) / 0.2, 0.0, 1.0)
                ref[sel, _AXIS_COL[s.axis]] = s.amplitude * ramp * np.sin(
                    2 * np.pi * (s.f0 * tau + 0.5 * k * tau ** 2))
            elif s.kind == "thrust_steps":
                # +s, -s, 0, -s, +s, 0: zero net velocity *and* displacement per period
                ph = np.floor(tau / s.hold).astype(int) % 6
                ref[sel, R_THRUST] = self.hover_thrust * (1 + np.choose(
                    ph, [s.amplitude, -s.amplitude, 0.0, -s.amplitude, s.amplitude, 0.0]))
        return ref

    __call__ = reference

    def events(self) -> list[dict]:
        """Segment starts as log events (kind ``manoeuvre``)."""
        return [{"t": t0, "kind": "manoeuvre", "segment": s.kind, "axis": s.axis,
                 "duration": s.duration, "amplitude": s.amplitude}
                for s, t0 in zip(self.segments, self.starts)]


def identification_manoeuvre(hover_thrust: float, *, tilt_deg: float = 6.0, yaw_deg: float = 10.0,
                             thrust_step: float = 0.10, hold: float = 0.25,
                             max_thrust: float = float("inf"), chirps: bool = True,
                             repeats: int = 3) -> Manoeuvre:
    """The default sequence: settle, doublets on each axis, chirps, thrust steps (≈ 30 s)."""
    a, ay = np.radians(tilt_deg), np.radians(yaw_deg)
    seg = [Segment("hover", 1.5)]
    for ax, amp in (("roll", a), ("pitch", a), ("yaw", ay)):
        seg.append(Segment("doublet", 3 * hold * repeats, ax, amp, hold=hold))
        seg.append(Segment("hover", 0.5))
    if chirps:
        for ax, amp, f1 in (("roll", 0.5 * a, 5.0), ("pitch", 0.5 * a, 5.0),
                            ("yaw", 0.5 * ay, 3.0)):
            seg.append(Segment("chirp", 4.0, ax, amp, f0=0.5, f1=f1))
            seg.append(Segment("hover", 0.5))
    seg.append(Segment("thrust_steps", 6 * 0.4 * repeats, amplitude=thrust_step, hold=0.4))
    seg.append(Segment("hover", 1.0))
    return Manoeuvre(hover_thrust, seg, max_tilt_deg=10.0, max_thrust=max_thrust)
