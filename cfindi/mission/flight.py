"""Progress events and the per-flight context the mission steps run on."""
from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from cfindi.offboard.safety import Mode

if TYPE_CHECKING:
    from cfindi.mission.recorder import FlightRecorder
    from cfindi.offboard.controller import FlightController
    from cfindi.offboard.reference import ReferenceTrack


@dataclass(frozen=True)
class Progress:
    """A progress event: ``kind`` in start | done | info | failsafe | end."""

    step: int
    n_steps: int
    title: str
    kind: str
    text: str
    t: float


class StepHost(Protocol):
    """What a Flight needs of the :class:`~cfindi.mission.runner.MissionRunner` running it
    (a protocol, so that flight.py and steps.py do not import the runner)."""

    clock: Callable[[], float]  #: flight clock [s]
    _cancel: threading.Event  #: set when the mission is cancelled
    _wake: threading.Event  #: set to end a wait early

    def _emit(self, step: int, title: str, kind: str, text: str) -> None: ...


class Flight:
    """Everything a running step needs (built by the runner)."""

    def __init__(self, runner: StepHost, vehicle, ctrl: FlightController,
                 reference: ReferenceTrack, recorder: FlightRecorder) -> None:
        self.runner = runner
        self.vehicle = vehicle
        self.ctrl = ctrl
        self.reference = reference
        self.recorder = recorder
        self.clock = runner.clock
        self.ground_z = 0.0
        self.airborne = False

    @property
    def failsafe_active(self) -> bool:
        return self.ctrl.safety.mode != Mode.NOMINAL

    @property
    def stopping(self) -> bool:
        return self.runner._cancel.is_set() or self.failsafe_active

    def wait(self, seconds: float, honour_cancel: bool = True) -> None:
        """Wait ``seconds`` of flight; returns early on cancel or failsafe."""
        cancel = self.runner._cancel
        self.clock.wait_for(lambda: self.failsafe_active or (honour_cancel and cancel.is_set()),
                            seconds, wake=self.runner._wake)

    def say(self, text: str) -> None:
        self.runner._emit(-1, "", "info", text)
