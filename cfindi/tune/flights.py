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


class _FlightEndHold:
    """Lockstep: keeps sim time from running between the mission runner's ``leave()`` at the
    end of its flight and the tune's ``participate()`` again (else the mock advances a
    load-dependent number of periods on the ground and the next flight's noise differs).

    A helper thread participates and waits in the clock until ``thread`` (the runner's) has
    left; released at the next tick, it holds time (busy, outside the clock) until
    :meth:`release`, called once the tune participates again."""

    def __init__(self, clock, thread: threading.Thread) -> None:
        self.clock, self.thread = clock, thread
        self._go = threading.Event()
        self._in = threading.Event()
        self._t = threading.Thread(target=self._run, name="tune-flight-end-hold", daemon=True)
        self._t.start()
        self._in.wait(5.0)

    def _left(self) -> bool:
        # the clock has no public "is participating" query; read-only look at its set
        return self.thread not in getattr(self.clock, "_participants", ())

    def _run(self) -> None:
        self.clock.participate()
        self._in.set()
        try:
            self.clock.wait_for(self._left, 1e6, wake=self._go)
            self._go.wait(60.0)   # wall: holding sim time until the tune participates again
        finally:
            self.clock.leave()

    def release(self) -> None:
        self._go.set()
        self._t.join(5.0)

def _mission(run: TuneRun, path: Path, *, thrust_map: Path | None = None, scale: float = 1.0,
             mode: str | None = None):
    """The mission of ``path`` in the tune's mode, safety overrides applied, disturbance steps
    dropped off the mock, excitation scaled by ``scale`` (re-excitation: within the limits)."""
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
    r = MissionRunner(mission, vehicle=v, out_dir=out, clock=v.clock)
    r.progress.connect(lambda p: run.say(stage, p.text) if p.kind != "start" else None)
    run._runner = r
    hold = None
    me = threading.current_thread()
    if is_lockstep(v.clock) and me in getattr(v.clock, "_participants", ()):
        hold = _FlightEndHold(v.clock, me)
    try:
        rep = r.run()
        if hold is not None:   # sim time waits for the tune again (TuneRun.run participates)
            v.clock.participate()
            hold.release()
            hold = None
        if threading.current_thread() is threading.main_thread():
            r.save_plots()
    finally:
        run._runner = None
        if hold is not None:
            hold.release()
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
