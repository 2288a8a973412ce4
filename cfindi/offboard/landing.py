"""One landing, for missions (:func:`cfindi.mission.steps.step_land`) and interactive flights
(:meth:`cfindi.offboard.session.FlightSession.land`): the reference ramps down to the take-off
altitude, then the motors go off once the vehicle is down (pure: position getter and time
injected; the callers wait in their own way).

    landing = begin_landing(reference, ground_z, duration, now, pos, ctrl)
    while landing(clock()) is None: ...      # True when done (motors off for IDLE_S)
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from cfindi.offboard.reference import ReferenceTrack

LAND_ALT_DONE = 0.03  #: altitude [m] above the take-off point below which the vehicle is down
LAND_EXTRA_S = 2.0  #: time [s] after the descent ramp allowed to get down
IDLE_S = 0.3  #: stop setpoints [s] before a landing is reported done (motors off)


class Landing:
    """After the descent ramp (ends ``t_end`` [s]): wait until the altitude above ``ground_z``
    (NED [m]; ``pos()`` may return None = unknown) is below :data:`LAND_ALT_DONE` (or
    :data:`LAND_EXTRA_S` passed), then motors off (``ctrl.ground_idle``: stop setpoints) and
    done :data:`IDLE_S` later. ``ground`` is the touchdown point (NED [m])."""

    def __init__(self, pos: Callable[[], np.ndarray | None], ground_z: float, t_end: float,
                 ctrl: Any, ground: tuple[float, float, float] | None = None) -> None:
        self.pos, self.ground_z, self.t_end, self.ctrl = pos, ground_z, t_end, ctrl
        self.ground = ground
        self.t_idle = math.inf

    def motors_off(self, now: float) -> None:
        """Stop the motors now (also when a failsafe takes the landing over)."""
        if self.t_idle == math.inf:
            self.ctrl.ground_idle = True
            self.t_idle = now

    def __call__(self, now: float) -> bool | None:
        """None: not yet; True: down and the motors off for :data:`IDLE_S`."""
        if now < self.t_end:
            return None
        if self.t_idle == math.inf:
            p = self.pos()
            alt = math.inf if p is None else self.ground_z - float(p[2])
            if alt > LAND_ALT_DONE and now < self.t_end + LAND_EXTRA_S:
                return None
            self.motors_off(now)
        return True if now >= self.t_idle + IDLE_S else None


def begin_landing(reference: ReferenceTrack, ground_z: float, duration: float, now: float,
                  pos: Callable[[], np.ndarray | None], ctrl: Any) -> Landing:
    """Ramp ``reference`` from its target straight down to ``ground_z`` (NED [m]) in
    ``duration`` [s] from ``now`` [s]; the returned :class:`Landing` tells when it is done."""
    p = reference.target()
    ground = (float(p[0]), float(p[1]), float(ground_z))
    duration = reference.ramp_to(ground, duration, now)  # at most the reference's speed_max
    return Landing(pos, ground_z, now + duration, ctrl, ground)
