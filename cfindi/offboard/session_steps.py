"""Pieces of :class:`cfindi.offboard.session.FlightSession`: its event and command-handle types,
its command admission and the completion check of its motion commands (pure: position getter
and time injected; the landing's is :class:`cfindi.offboard.landing.Landing`)."""
from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cfindi.errors import ConfigError
from cfindi.offboard.safety import Mode, SafetyConfig, inside_fence

Verdict = bool | str | None  #: None: not yet; True: done; str: failed (why)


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


def checked_goto(pos_ned: Any, yaw: float | None, duration: float,
                 safety: SafetyConfig) -> np.ndarray:
    """A go-to's target as a (3,) NED [m] array; ConfigError for non-finite coordinates, yaw
    [rad] or duration [s] (< 0), or a target outside the geofence."""
    p = np.asarray(pos_ned, float)
    bad_yaw = yaw is not None and not math.isfinite(yaw)
    if p.shape != (3,) or not np.all(np.isfinite(p)) or bad_yaw \
            or not (math.isfinite(duration) and duration >= 0):
        raise ConfigError(f"go-to needs 3 finite NED coordinates, a finite yaw and a duration "
                          f">= 0, got {pos_ned}, {yaw}, {duration}")
    if not inside_fence(p, safety):
        raise ConfigError(f"go-to target {p.round(3).tolist()} m NED is outside the geofence "
                          f"{safety.fence_min}..{safety.fence_max}")
    return p


def failsafe_state(estop: bool, ctrl: Any) -> tuple[str, str, str, bool] | None:
    """The session state a latched e-stop or a controller failsafe forces: ``(state, text, why,
    motors_stopped)``, or None while the controller (None before the loop exists) is nominal."""
    if not estop and (ctrl is None or ctrl.safety.mode == Mode.NOMINAL):
        return None
    mode = Mode.ESTOP if ctrl is None else ctrl.safety.mode
    why = ctrl.safety.reason if ctrl is not None and mode != Mode.NOMINAL \
        else "emergency stop requested"
    stopped = estop or mode in (Mode.STOPPED, Mode.ESTOP)
    if estop or mode == Mode.ESTOP:
        return "estop", f"emergency stop: {why}", why, stopped
    return "failsafe", f"failsafe {mode.value}: {why}", why, stopped


def open_flight_log(path: Any, loop: Any, session: Any) -> Any:
    """The crash-safe flight log of an interactive flight: a :class:`cfindi.mission.recorder.
    FlightRecorder` on the loop's stream and controller, rows written, not kept in memory
    (``session``: the :class:`~cfindi.offboard.session.FlightSession`, for the sidecar).
    ConfigError when ``path`` cannot be written."""
    from cfindi.logs.meta import LogMeta
    from cfindi.mission.recorder import FlightRecorder

    meta = LogMeta(source="cfindi session",
                   vehicle={"name": session.vehicle_name,
                            "uri": str(getattr(session.vehicle, "uri", ""))},
                   controller={"mode": session.mode, "gains": session.gains_label},
                   rate_hz=session.rate_hz)
    try:
        return FlightRecorder(path, loop.stream, loop.ctrl, meta, keep_arrays=False)
    except OSError as exc:
        raise ConfigError(f"cannot write the flight log {path}: {exc}") from exc
