"""Simulation clock policies: how far the 1 kHz simulation may advance at a wall-clock instant.

* ``realtime`` (or a float factor): sim time follows the wall clock (x factor);
* ``max``: as fast as the CPU allows;
* ``stepped``: only when :meth:`SimClock.advance` is called (deterministic tests);
* ``lockstep``: stepped, the steps granted by the ground station's acknowledgements over the
  link (:mod:`cfindi.lockstep_wire`, docs/lockstep.md): sim time advances only when the ground
  station has acted on the previous period.
Inactivity timeouts of the link always use the wall clock (they are a property of the client).
"""
from __future__ import annotations

import math
import time

from cfindi.errors import ConfigError

SIM_DT = 1e-3  #: main-loop period [s] (fw RATE_MAIN_LOOP = 1 kHz)


def parse_speed(speed: str | float) -> float:
    """'realtime' -> 1.0, 'max' -> inf, 'stepped'/'lockstep' -> 0.0, a number -> that factor."""
    if isinstance(speed, (int, float)):
        f = float(speed)
    elif speed == "realtime":
        f = 1.0
    elif speed == "max":
        f = math.inf
    elif speed in ("stepped", "lockstep"):
        f = 0.0
    else:
        try:
            f = float(speed)
        except ValueError:
            raise ConfigError(f"speed {speed!r}: use realtime, max, stepped, lockstep or a factor"
                              ) from None
    if math.isnan(f) or f < 0:
        raise ConfigError(f"speed {speed!r} must be >= 0")
    return f


class SimClock:
    """Counts 1 kHz steps and says how many may run now."""

    def __init__(self, speed: str | float = "realtime") -> None:
        self.factor = parse_speed(speed)
        self.lockstep = speed == "lockstep"  #: steps granted by ground-station acks
        self.steps = 0
        self._wall0 = time.perf_counter()
        self._step0 = 0
        self.target_steps = 0  # stepped mode

    @property
    def stepped(self) -> bool:
        return self.factor == 0.0

    @property
    def t(self) -> float:
        """Sim time [s] since boot."""
        return self.steps * SIM_DT

    @property
    def ms(self) -> float:
        return self.steps * 1e3 * SIM_DT

    def restart(self) -> None:
        """Re-anchor real-time pacing at the current step (after a pause or a mode change)."""
        self._wall0 = time.perf_counter()
        self._step0 = self.steps

    def pending(self, now: float) -> int:
        """Steps that are due at wall time ``now`` (may be huge for 'max': caller chunks)."""
        if self.stepped:
            return max(0, self.target_steps - self.steps)
        if math.isinf(self.factor):
            return 1 << 30
        due = self._step0 + int((now - self._wall0) * self.factor / SIM_DT)
        return max(0, due - self.steps)

    def wall_until_next(self, now: float) -> float:
        """Seconds of wall time until the next step is due (0 if due now; inf if stepped idle)."""
        if self.stepped:
            return 0.0 if self.target_steps > self.steps else math.inf
        if math.isinf(self.factor):
            return 0.0
        t_next = self._wall0 + (self.steps + 1 - self._step0) * SIM_DT / self.factor
        return max(0.0, t_next - now)

    def wall_until_ms(self, sim_ms: float, now: float) -> float:
        """Wall seconds until sim time ``sim_ms`` is reached (inf if never / stepped)."""
        if math.isinf(sim_ms) or self.stepped:
            return math.inf
        if math.isinf(self.factor):
            return 0.0
        t = self._wall0 + (sim_ms * 1e-3 / SIM_DT - self._step0) * SIM_DT / self.factor
        return max(0.0, t - now)

    def lag(self, now: float) -> float:
        """Sim-time drift behind the wall clock [s] (realtime modes), for the pacing bench."""
        if self.stepped or math.isinf(self.factor):
            return 0.0
        return (now - self._wall0) * self.factor - (self.steps - self._step0) * SIM_DT
