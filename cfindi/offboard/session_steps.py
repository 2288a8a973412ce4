"""Pieces of :class:`cfindi.offboard.session.FlightSession`: its event and command-handle types,
its command admission and the completion checks of its motion commands (pure: position getter
and time injected)."""
from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cfindi.offboard.safety import Mode

Verdict = bool | str | None  #: None: not yet; True: done; str: failed (why)
LAND_ALT_DONE = 0.03  #: altitude [m] below which a landing counts as on the ground
LAND_EXTRA_S = 2.0  #: time [s] after the descent ramp allowed to get there
IDLE_S = 0.3  #: stop setpoints [s] before a landing is reported done (motors off)


@dataclass(frozen=True)
class SessionEvent:
    """``kind``: state | info | done | failed | failsafe | error; ``state`` after the event;
    ``t`` [s] since the session was created."""

    kind: str
    text: str
    state: str
    t: float


class Command:
    """Handle of one queued command; ``done`` is set when it completed (``ok``) or failed."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.done = threading.Event()
        self.ok: bool | None = None
        self.message = ""

    def finish(self, ok: bool, message: str = "") -> None:
        if not self.done.is_set():
            self.ok, self.message = ok, message
            self.done.set()

    def wait(self, timeout: float | None = None) -> bool:
        """True when the command completed successfully within ``timeout`` [s]."""
        return self.done.wait(timeout) and bool(self.ok)


class Arrival:
    """Done when ``pos()`` (NED [m]) is within ``tol`` [m] of ``target`` after the ramp ends at
    ``t_end`` [s]; failed ``settle_s`` [s] later if it is not."""

    def __init__(self, pos: Callable[[], np.ndarray], target: np.ndarray, t_end: float,
                 tol: float, settle_s: float) -> None:
        self.pos, self.target, self.t_end = pos, np.asarray(target, float), t_end
        self.tol, self.settle_s = tol, settle_s

    def __call__(self, now: float) -> Verdict:
        if now < self.t_end:
            return None
        err = float(np.linalg.norm(self.pos() - self.target))
        if err <= self.tol:
            return True
        if now > self.t_end + self.settle_s:
            return (f"not within {self.tol:g} m of the target {self.settle_s:g} s after the ramp "
                    f"(error {err:.3f} m); holding the target")
        return None


class Landing:
    """After the descent ramp (ends ``t_end`` [s]): wait until the altitude above ``ground_z``
    (NED [m]) is below :data:`LAND_ALT_DONE` (or :data:`LAND_EXTRA_S` passed), then motors off
    (``ctrl.ground_idle``: stop setpoints) and done :data:`IDLE_S` later."""

    def __init__(self, pos: Callable[[], np.ndarray], ground_z: float, t_end: float,
                 ctrl: Any) -> None:
        self.pos, self.ground_z, self.t_end, self.ctrl = pos, ground_z, t_end, ctrl
        self.t_idle = math.inf

    def __call__(self, now: float) -> Verdict:
        if now < self.t_end:
            return None
        if self.t_idle == math.inf:
            alt = self.ground_z - float(self.pos()[2])
            if alt > LAND_ALT_DONE and now < self.t_end + LAND_EXTRA_S:
                return None
            self.ctrl.ground_idle = True
            self.t_idle = now
        return True if now >= self.t_idle + IDLE_S else None


def refusal(estop: bool, ctrl: Any, *, need_ready: bool, ready: bool, started: bool) -> str:
    """Why a command may not run now ("" if it may): a latched e-stop, a failsafe of the
    controller ``ctrl`` (None before the loop exists), or a session that is not ready."""
    if estop:
        return "emergency stop is latched (reboot the vehicle, start a new session)"
    if ctrl is not None and ctrl.safety.mode != Mode.NOMINAL:
        return f"failsafe {ctrl.safety.mode.value} ({ctrl.safety.reason}): start a new session"
    if need_ready and not ready:
        return "the session did not start" if started else "not started"
    return ""
