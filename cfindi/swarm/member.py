"""One vehicle of a swarm: the single-vehicle :class:`~cfindi.mission.runner.MissionRunner` with
the swarm's step barriers, the "hold" the swarm asks for, and failsafes triggered from outside.

The flight itself (connection, preflight, onboard/offboard loop, failsafes, recording, criteria,
report) is the single-vehicle code, unchanged.
"""
from __future__ import annotations

import math
import threading
from typing import TYPE_CHECKING

import numpy as np

from cfindi.mission.runner import MissionRunner
from cfindi.offboard.safety import Mode

if TYPE_CHECKING:
    from cfindi.mission.flight import Flight
    from cfindi.swarm.gate import StepGate
    from cfindi.swarm.spec import StepPlan, VehicleSpec


class MemberRunner(MissionRunner):
    """``MissionRunner`` of vehicle ``spec`` inside a swarm (``gate``: the shared barriers)."""

    def __init__(self, spec: VehicleSpec, gate: StepGate, *, reach_tol: float,
                 reach_timeout: float, **kw) -> None:
        super().__init__(spec.mission, **kw)
        self.spec = spec
        self.name = spec.name
        self.gate = gate
        self.reach_tol = reach_tol
        self.reach_timeout = reach_timeout
        self.hold_until = math.inf  #: host time until which the swarm holds this vehicle
        self._held = threading.Event()
        self.notes: list[str] = []  #: swarm events of this vehicle (reach timeouts, holds)
        self.ready = threading.Event()  #: the flight loop runs (state known)

    # -- from the swarm (any thread) -----------------------------------------------------------
    def hold(self, seconds: float, reason: str) -> None:
        """Stop where the reference is now for ``seconds``, then land (unless released)."""
        f = self.flight
        if f is None or self._held.is_set():
            return
        now = self.clock()
        f.reference.hold(tuple(float(v) for v in f.reference.target()), now=now)
        self.hold_until = now + seconds
        self._held.set()
        self.notes.append(f"held at {now - self._t0:.2f} s: {reason}")
        self._emit(-1, "", "info", f"holding {seconds:g} s ({reason})")
        self._wake.set()

    def estimated_position(self) -> np.ndarray | None:
        f = self.flight
        st = None if f is None else f.ctrl.state
        return None if st is None else np.asarray(st.pos, float)

    @property
    def in_failsafe(self) -> bool:
        f = self.flight
        return f is not None and f.ctrl.safety.mode != Mode.NOMINAL

    # -- hooks into the single-vehicle runner ------------------------------------------------
    def _run(self) -> None:
        try:
            super()._run()
        finally:
            self.gate.leave(self.name)

    def _run_step(self, f: Flight, step) -> None:
        self.ready.set()
        if step is None:  # the cancel landing
            return super()._run_step(f, step)
        plan: StepPlan = self.spec.plan[step.index]
        stop = lambda: f.stopping  # noqa: E731
        if self._held.is_set():
            self._wait_hold(f)
            return
        if plan.sync and not self.gate.wait(("start", plan.index), self.name, plan.participants,
                                            abort=lambda: stop() or self._held.is_set()):
            if self._held.is_set():
                self._wait_hold(f)
            return
        super()._run_step(f, step)
        if plan.wait_all and not f.stopping and not self._held.is_set():
            self._await_reach(f, plan)

    def _await_reach(self, f: Flight, plan: StepPlan) -> None:
        """Stay on the step's target until this vehicle is within ``reach_tol``, then wait for
        the others (both bounded by ``reach_timeout``)."""
        deadline = self.clock() + self.reach_timeout
        target = np.asarray(f.reference.target(), float)
        while not f.stopping and self.clock() < deadline:
            p = self.estimated_position()
            if p is not None and float(np.linalg.norm(p - target)) <= self.reach_tol:
                break
            self._wake.wait(0.02)
        else:
            if not f.stopping:
                self.notes.append(f"step {plan.index + 1}: target not reached within "
                                  f"{self.reach_timeout:g} s")
        left = max(0.0, deadline - self.clock())
        if not self.gate.wait(("reach", plan.index), self.name, plan.participants,
                              abort=lambda: f.stopping or self._held.is_set(), timeout=left):
            if not f.stopping and not self._held.is_set():
                self.notes.append(f"step {plan.index + 1}: the others did not all reach their "
                                  f"targets within {self.reach_timeout:g} s")

    def _wait_hold(self, f: Flight) -> None:
        """Held by the swarm: keep hovering until the hold time is over, then land."""
        while not f.stopping and self.clock() < self.hold_until:
            self._wake.wait(0.05)
        if not f.failsafe_active:
            self.cancel()  # the runner lands it (its cancel path) after this step
