"""The motion command bodies of :class:`cfindi.offboard.session.FlightSession` (take-off, go
to, hold, land), run on the session's worker thread: each sets the reference and leaves a
pending check (:class:`~cfindi.offboard.session_steps.Arrival` or a landing) that the session's
watch advances. The session holds the state they use (``loop``, ``clock``, ``airborne``,
``ground_z``, ``_pending``, ``_set_state``)."""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from cfindi.errors import ConfigError
from cfindi.offboard.landing import begin_landing
from cfindi.offboard.session_steps import Arrival, Command


class MotionCommands:
    """Mixin: the motion bodies of a flight session (state lives in the session)."""

    loop: Any
    vehicle: Any
    clock: Any
    airborne: bool
    ground_z: float
    state: str
    settle_tol: float
    settle_s: float
    _pending: Any
    _set_state: Callable[..., None]

    def _pos(self) -> np.ndarray:
        return self.loop.ctrl.state.pos.copy()

    def _arrival(self, target: np.ndarray, t_end: float) -> Arrival:
        return Arrival(self._pos, target, t_end, self.settle_tol, self.settle_s)

    def _do_takeoff(self, cmd: Command, height: float, duration: float, arm: bool) -> None:
        relanding = self.airborne and self.state == "landing"  # climb again from the descent
        if self.airborne and not relanding:
            raise ConfigError("already flying: use go-to or land")
        if arm:
            self.vehicle.arm()
        ctrl, ref = self.loop.ctrl, self.loop.reference
        now = self.clock()
        if relanding:
            p0 = ref.at(now)[0]
        else:
            p0 = self._pos()
            self.ground_z = float(p0[2])
            ref.hold(tuple(p0), now=now)
            ctrl.reset_metrics()
        target = np.array([p0[0], p0[1], self.ground_z - height])
        ctrl.ground_idle = False
        duration = ref.ramp_to(tuple(target), duration, now)  # at most speed_max
        self.airborne = True
        self._set_state("takeoff", f"take-off to {height:g} m in {duration:g} s")
        self._pending = (cmd, self._arrival(target, now + duration), self._hovering)

    def _need_airborne(self) -> None:
        if not self.airborne:
            raise ConfigError("not flying: take off first")

    def _do_goto(self, cmd: Command, target: np.ndarray, yaw: float | None,
                 duration: float) -> None:
        self._need_airborne()
        now = self.clock()
        duration = self.loop.reference.ramp_to(tuple(target), duration, now, yaw=yaw)
        self._set_state("moving", f"go to {target.round(3).tolist()} m NED in {duration:g} s")
        self._pending = (cmd, self._arrival(target, now + duration), self._hovering)

    def _do_hold(self, cmd: Command) -> None:
        self._need_airborne()
        now = self.clock()
        p, _ = self.loop.reference.at(now)
        self.loop.reference.hold(tuple(p), now=now)
        self._set_state("flying", f"holding {np.round(p, 3).tolist()} m NED")
        cmd.finish(True, "holding")

    def _do_land(self, cmd: Command, duration: float) -> None:
        self._need_airborne()
        if not (math.isfinite(duration) and duration > 0):
            raise ConfigError(f"landing duration must be > 0, got {duration}")
        landing = begin_landing(self.loop.reference, self.ground_z, duration, self.clock(),
                                self._pos, self.loop.ctrl)
        self._set_state("landing", f"landing in {duration:g} s")
        self._pending = (cmd, landing, self._landed)

    def _hovering(self, ok: bool) -> None:
        self._set_state("flying", "holding the target" + ("" if ok else " (not reached)"))

    def _landed(self, ok: bool) -> None:
        self.airborne = False
        self._set_state("landed", "landed, motors off")
