"""The tune's flights: missions in the tune's mode, one flight through the mission runner,
repeated validation flights, and the identification flight with its µSD-deck log."""
from __future__ import annotations

import threading
from pathlib import Path
from typing import Any, Protocol

from cfindi.clock import as_clock, is_lockstep
from cfindi.errors import ConfigError
from cfindi.tune.usd import new_log, snapshot, start_logging, stop_logging


class TuneRun(Protocol):
    """What a stage uses of its run (implemented by :class:`cfindi.tune.pipeline.TuneRun`;
    typed here so the stages do not import the pipeline that calls them)."""

    opts: Any
    state: dict[str, Any]
    data: Any
    vehicle: Any
    confirm: Any
    usd_ready: Any
    _runner: Any

    def say(self, text: str) -> None: ...


class StageFailed(Exception):
    """A stage could not finish (flight aborted by a failsafe, cancelled, link lost)."""

    def __init__(self, text: str, data: dict | None = None) -> None:
        super().__init__(text)
        self.data = data or {}


def _flying(v) -> bool:
    try:
        return bool(v.supervisor_state()["is_flying"])
    except Exception:  # noqa: BLE001 - no supervisor port: the thrust check below decides
        return False


def _await_landed(v, timeout: float = 8.0) -> bool:
    """After a landing the supervisor needs a moment to leave "flying": wait for it, ``timeout``
    [s] of the vehicle's clock (a lockstep mock's sim time advances only in such waits)."""
    clk = as_clock(getattr(v, "clock", None))
    deadline = clk.now() + timeout
    while _flying(v):
        if clk.now() > deadline:
            return False
        clk.sleep(0.2)
    return True


class _HeldClock:
    """The vehicle's lockstep clock as the tune's mission runners see it: everything is the
    clock's, except that ``leave()`` of the tune's own thread is ignored. The tune's thread
    participates for the whole tune (TuneRun.run), so sim time never runs between a runner's
    end of flight and the tune's next step (a runner's leave() would otherwise let the mock
    advance a load-dependent number of periods on the ground, and the next flight differ)."""

    def __init__(self, clock, keep: threading.Thread) -> None:
        self._clock, self._keep = clock, keep

    def leave(self, thread: threading.Thread | None = None) -> None:
        if (thread or threading.current_thread()) is not self._keep:
            self._clock.leave(thread)

    def __call__(self) -> float:
        return self._clock()

    def __getattr__(self, name: str):
        return getattr(self._clock, name)


def _mission(run: TuneRun, path: Path, *, thrust_map: Path | None = None, scale: float = 1.0,
             mode: str | None = None):
    """The mission of ``path`` in the tune's mode, safety overrides applied, disturbance steps
    dropped off the mock, heading steps (``goto`` with ``yaw``) dropped in offboard mode,
    excitation scaled by ``scale`` (re-excitation: within the limits)."""
    from cfindi import tomlio
    from cfindi.mission.spec import mission_from_dict

    data = tomlio.load_file(path, "tune mission")
    head = dict(data["mission"])
    head["mode"] = mode or run.opts.mode
    head["safety"] = {**head.get("safety", {}), **run.opts.safety}
    if thrust_map is not None:
        head["thrust_map"] = str(thrust_map)
    steps = []
    for s in data["steps"]:
        s = dict(s)
        if s["type"] == "disturb" and not run.data("preflight").get("mock", False):
            continue
        if s["type"] == "goto" and "yaw" in s and head["mode"] == "offboard":
            continue   # heading steps: the firmware INDI ignores the yaw of attitude setpoints
        if scale != 1.0 and s["type"] == "excite":
            s["duration"] = float(s["duration"]) * scale
        if scale != 1.0 and s["type"] == "thrust_steps":
            s["repeat"] = float(min(4, int(s.get("repeat", 2)) + 1))
            s["amplitude"] = min(0.2, float(s.get("amplitude", 0.1)) * scale)
        steps.append(s)
    return mission_from_dict({"mission": head, "steps": steps}, source=str(path),
                             base=Path(path).parent)


def _fly(run: TuneRun, stage: str, mission, out: Path) -> dict:
    from cfindi.mission.runner import MissionRunner

    v = run.vehicle
    if not _await_landed(v):
        raise ConfigError("the vehicle is flying: land it first")
    clock = _HeldClock(v.clock, threading.current_thread()) if is_lockstep(v.clock) else v.clock
    r = MissionRunner(mission, vehicle=v, out_dir=out, clock=clock)
    r.progress.connect(lambda p: run.say(stage, p.text) if p.kind != "start" else None)
    run._runner = r
    try:
        rep = r.run()
        if threading.current_thread() is threading.main_thread():
            r.save_plots()
    finally:
        run._runner = None
    d = {"status": rep.status, "reason": rep.reason, "log": rep.log, "plots": rep.plots,
         "report": rep.to_dict()}
    if rep.status != "completed":
        raise StageFailed(f"{mission.name} flight {rep.status}: {rep.reason}", d)
    return d

def fly_runs(run: TuneRun, stage: str, path: Path, n: int, *, thrust_map: Path | None = None
             ) -> dict:
    """``n`` flights of the mission ``path`` (folders ``stage``, ``stage_2``, ...); the first
    flight's fields at the top level (its log feeds the disturbance analysis), every flight's
    in ``runs``."""
    runs = []
    for k in range(n):
        sub = stage if k == 0 else f"{stage}_{k + 1}"
        if n > 1:
            run.say(stage, f"validation flight {k + 1}/{n}")
        runs.append(_fly(run, stage, _mission(run, path, thrust_map=thrust_map),
                         run.opts.out / sub))
    return {**runs[0], "runs": runs}


def _identification_flight(run: TuneRun, stage: str, mission, out: Path) -> dict:
    """One identification flight; with the µSD deck also logged on the card (tune/usd.py).
    ``d["estimate_log"]`` is the log the estimators use, ``d["source"]`` usd | radio and
    ``d["source_note"]`` why."""
    v = run.vehicle
    deck = run.data("preflight").get("usd_deck", False)
    folder = run.opts.usd
    before = snapshot(folder)
    if deck:
        start_logging(v)
    try:
        d = _fly(run, stage, mission, out)
    finally:
        if deck:
            try:
                stop_logging(v)
            except Exception as exc:  # noqa: BLE001 - the radio log is the fallback
                run.say(stage, f"could not stop the µSD logging: {exc}")
    d.update(estimate_log=d["log"], source="radio")
    if not deck:
        d["source_note"] = "no µSD deck: the 100 Hz radio log"
    elif folder is None:
        d["source_note"] = ("µSD deck present but no --usd DIR given: the 100 Hz radio log "
                            "(copy the card's files to a folder and pass --usd to use them)")
    else:
        found = new_log(folder, before)
        if found is None and not run.data("preflight").get("mock") and run.usd_ready is not None:
            run.usd_ready(Path(folder))   # a real card: the user copies its files, then returns
            found = new_log(folder, before)
        if found is None:
            d["source_note"] = f"no new µSD log in {folder}: the 100 Hz radio log"
        else:
            d.update(estimate_log=str(found), source="usd",
                     source_note=f"µSD deck log {found} (500 Hz)")
    run.say(stage, "identification log: " + d["source_note"])
    return d


def _ident_mission(run: TuneRun, scale: float = 1.0):
    """The identification mission, always flown by the onboard INDI: the estimators need the
    plant excited (yaw heading steps included, which offboard attitude setpoints cannot fly),
    not a particular outer loop; in offboard mode only the baseline and validation flights use
    the offboard loop."""
    return _mission(run, run.opts.identification, scale=scale, mode="onboard")
