"""What a display shows of a running swarm: one :class:`VehicleStatus` per vehicle.

    board = StatusBoard(runner)          # before runner.run(); subscribes to runner.progress
    for s in board.snapshot():           # any thread, any time (e.g. a GUI timer at 10-20 Hz)
        print(s.name, s.phase, s.mode, s.pos_ned, s.step)

The board only reads: the members' latest estimates and failsafe modes, and the last progress
event of each vehicle. The commands are the runner's (``cancel`` = land all,
``emergency_stop()`` = all, ``land(name)`` / ``emergency_stop(name)`` = one vehicle).
"""
from __future__ import annotations

import threading
from dataclasses import dataclass

from cfindi.offboard.safety import Mode


@dataclass(frozen=True)
class VehicleStatus:
    """One vehicle as displayed.

    ``phase``: waiting (not flying yet) | flying | held | failsafe | landing (asked to land) |
    estop | the final mission status (completed, aborted, cancelled, error, refused).
    ``mode``: the failsafe state machine's mode (nominal, hover, land, stopped, estop; "" before
    the flight loop runs). ``pos_ned``: latest estimated position [m NED] or None.
    """

    name: str
    uri: str
    phase: str
    mode: str
    pos_ned: tuple[float, float, float] | None
    step: str
    text: str


class StatusBoard:
    """Per-vehicle status of ``runner`` (a :class:`~cfindi.swarm.runner.SwarmRunner`)."""

    def __init__(self, runner) -> None:
        self.runner = runner
        self._lock = threading.Lock()
        self._step: dict[str, str] = {}
        self._text: dict[str, str] = {}
        #: the swarm's own messages (connecting, preflight lines, separation, ...), oldest first
        self.swarm_lines: list[str] = []
        runner.progress.connect(self._on_progress)

    def _on_progress(self, name: str, p) -> None:  # any thread
        with self._lock:
            if isinstance(p, str):
                self.swarm_lines.append(p)
                return
            if p.title and p.step >= 0:
                self._step[name] = f"{p.step + 1}/{p.n_steps} {p.title}"
            if p.text:
                self._text[name] = f"{p.kind}: {p.text}"

    def snapshot(self) -> list[VehicleStatus]:
        """Every vehicle of the swarm, in file order."""
        members = {m.name: m for m in list(self.runner.members)}
        out = []
        with self._lock:
            step, text = dict(self._step), dict(self._text)
        for spec in self.runner.swarm.vehicles:
            m = members.get(spec.name)
            out.append(VehicleStatus(spec.name, spec.uri, _phase(self.runner, m),
                                     _mode(m), _pos(m), step.get(spec.name, ""),
                                     text.get(spec.name, "")))
        return out


def _mode(m) -> str:
    f = None if m is None else m.flight
    return "" if f is None else f.ctrl.safety.mode.value


def _pos(m) -> tuple[float, float, float] | None:
    p = None if m is None else m.estimated_position()
    return None if p is None else (float(p[0]), float(p[1]), float(p[2]))


def _phase(runner, m) -> str:
    if m is None or m._thread is None:
        return "waiting"
    if not m._thread.is_alive():
        return m.report.status
    f = m.flight
    if f is None:
        return "waiting"
    mode = f.ctrl.safety.mode
    if mode == Mode.ESTOP:
        return "estop"
    if mode != Mode.NOMINAL:
        return "failsafe"
    if m.name in runner.landing:
        return "landing"
    if m.hold_until < float("inf"):
        return "held"
    return "flying"
