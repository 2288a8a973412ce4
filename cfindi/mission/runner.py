"""Mission runner: one mission on one vehicle, in onboard or offboard mode (Python API of
``cfindi fly``; the GUI uses the same class).

    runner = MissionRunner(load_mission("missions/demo.toml"), uri="udp://127.0.0.1:19850",
                           mode="offboard", out_dir="out/demo")
    runner.progress.connect(lambda p: print(p.text))   # Progress events (runner thread)
    report = runner.run()          # blocking; or runner.start() + runner.join()
    runner.cancel()                # from any thread: remaining steps skipped, the vehicle lands
    runner.emergency_stop()        # motors off now, latched

Before anything is sent the mission is checked against the vehicle (``sim.*`` present for
disturbance steps, the INDI parameter file valid against the TOC, the link budget). Failsafes
(link loss, stale telemetry, geofence, tumble) abort the mission: the remaining steps are skipped
while the failsafe lands the vehicle; the report says why.
"""
from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np

from cfindi.clock import Clock, as_clock, is_lockstep
from cfindi.control.gains import ThesisGains, resolve_gains
from cfindi.errors import ConfigError, LinkError
from cfindi.fw import link_names as N
from cfindi.link.backend import budget_kind
from cfindi.link.events import Signal
from cfindi.link.planner import link_budget
from cfindi.logs.meta import LogMeta
from cfindi.mission.criteria import evaluate
from cfindi.mission.recorder import FlightRecorder
from cfindi.mission.flight import Flight, Progress
from cfindi.mission.report import MissionReport, StepReport, save_plots, summarise
from cfindi.mission.spec import Mission
from cfindi.mission.steps import RUNNERS, Window, step_land
from cfindi.offboard.control_loop import (ControlLoop, OuterLoopSetup, build_outer_loop,
                                          reconnect_in_background, select_onboard_indi)
from cfindi.offboard.controller import STATE_VARS
from cfindi.offboard.safety import Mode

_log = logging.getLogger(__name__)


class MissionRunner:
    """Run ``mission`` on ``vehicle`` (a connected :class:`~cfindi.link.Vehicle`) or ``uri``."""

    def __init__(self, mission: Mission, *, uri: str | None = None, vehicle=None,
                 mode: str | None = None, out_dir: str | Path | None = None,
                 gains: str | ThesisGains | None = None, connect_timeout: float = 10.0,
                 clock: Callable[[], float] | Clock | None = None) -> None:
        if (uri is None) == (vehicle is None):
            raise ValueError("give exactly one of uri= or vehicle=")
        self.mission = mission.with_mode(mode)
        self.uri = uri or vehicle.uri
        self._vehicle = vehicle
        self._owns_vehicle = vehicle is None
        self.out_dir = None if out_dir is None else Path(out_dir)
        #: host times [s] of the offboard loop's steps of the last run (None: not flown offboard)
        #: offboard gains: the explicit argument (a set name or a ThesisGains object), else the
        #: mission's set, else "firmware_like"; checked against the safe ranges before flying
        if gains is not None and not isinstance(gains, (str, ThesisGains)):
            raise ValueError(f"gains must be a set name or a ThesisGains, got {gains!r}")
        self.gains = gains if gains is not None else (self.mission.gains or "firmware_like")
        self.gains_name = self.gains if isinstance(self.gains, str) else self.gains.name
        self.connect_timeout = connect_timeout
        #: the one clock of this flight (wall time, or a lockstep mock's sim time): a plain
        #: ``() -> float`` callable is wrapped (waits on wall time)
        self.clock: Clock = as_clock(clock)
        self.progress: Signal[Progress] = Signal("mission.progress")
        self._cancel = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._t0 = self.clock()
        self.report = MissionReport(self.mission.name, self.mission.mode, self.uri)
        self.flight: Flight | None = None

    # -- control (any thread) -----------------------------------------------------------------
    def cancel(self) -> None:
        """Skip the remaining steps and land (Ctrl-C)."""
        self._cancel.set()
        self._wake.set()

    def emergency_stop(self) -> None:
        """Motors off immediately (latched); the mission ends as aborted."""
        self._cancel.set()
        if self.flight is not None:
            self.flight.ctrl.request_estop()
        elif self._vehicle is not None:
            self._vehicle.emergency_stop()
        self._wake.set()

    def start(self) -> threading.Thread:
        self._thread = threading.Thread(target=self.run, name=f"mission-{self.mission.name}",
                                        daemon=True)
        self._thread.start()
        return self._thread

    def join(self, timeout: float | None = None) -> MissionReport:
        if self._thread is not None:
            self._thread.join(timeout)
        return self.report

    def _emit(self, step: int, title: str, kind: str, text: str) -> None:
        self.progress.emit(Progress(step, len(self.mission.steps), title, kind, text,
                                    self.clock() - self._t0))

    # -- the run ------------------------------------------------------------------------------
    def run(self) -> MissionReport:
        """Fly the mission; never raises for flight problems (they end up in the report)."""
        rep = self.report
        if is_lockstep(self.clock):  # sim time waits for this thread between its clock waits
            self.clock.participate()
        self._t0 = self.clock()
        try:
            self._run()
            if rep.status == "running":
                rep.status = "completed"
        except ConfigError as exc:
            rep.status, rep.reason = "refused", str(exc)
        except LinkError as exc:
            if self.flight is None:  # not reached / refused before anything was flown
                rep.status, rep.reason = "refused", f"nothing flown: {exc}"
            else:
                rep.status, rep.reason = "error", f"link: {exc}"
            _log.info("mission %s: %s", rep.status, exc, exc_info=True)  # traceback: the log
            self._emergency_land()
        except Exception as exc:  # noqa: BLE001 - any failure ends in the report, and lands
            rep.status, rep.reason = "error", f"{type(exc).__name__}: {exc}"
            _log.exception("mission error")
            self._emergency_land()
        finally:
            rep.duration_s = self.clock() - self._t0
            self._finish()
            if is_lockstep(self.clock):  # the flight is over: sim time need not wait for us
                self.clock.leave()
        self._emit(-1, "", "end", f"mission {rep.status}: {'PASS' if rep.passed else 'FAIL'}")
        return rep

    def _connect(self):
        from cfindi.link.vehicle import Vehicle

        if self._vehicle is None:
            self._emit(-1, "", "info", f"connecting to {self.uri}")
            self._vehicle = Vehicle(self.uri, clock=self.clock)
            self._vehicle.connect(self.connect_timeout)
        return self._vehicle

    def _preflight(self, v) -> tuple[list[str], dict]:
        """Checks against the vehicle; nothing is sent before they all pass."""
        m = self.mission
        ltoc = v.telemetry.toc()
        ptoc = v.params.toc()
        if m.needs_sim and not all(n in ptoc for n in (N.SIM_ADD_MASS, *N.SIM_WIND)):
            raise ConfigError(f"{m.source}: disturbance steps need the mock's sim.* parameters; "
                              f"{self.uri} does not have them (not a mock?)")
        upload_values = {}
        if m.params is not None:
            from cfindi.params.indi_set import load_param_set, validate

            upload_values = validate(load_param_set(m.params), ptoc)
        names = list(STATE_VARS) + ([n for n in N.SIM_POS] if all(n in ltoc for n in N.SIM_POS) else [])
        plans = [v.telemetry.plan(STATE_VARS, m.telemetry_rate_hz)]
        if len(names) > len(STATE_VARS):
            plans.append(v.telemetry.plan(names[len(STATE_VARS):], m.telemetry_rate_hz))
        if m.log:
            plans.append(v.telemetry.plan(m.log, m.telemetry_rate_hz, prefer_compact=False))
        budget = link_budget(plans, setpoint_rate_hz=m.telemetry_rate_hz, kind=budget_kind(self.uri))
        self.report.budget = budget.to_dict()
        self._emit(-1, "", "info", budget.summary())
        if not budget.ok:
            raise ConfigError(f"telemetry plan exceeds the link budget: {budget.summary()}")
        if m.mode == "offboard":  # a bad gain set is refused before anything is sent
            resolve_gains(self.gains)
        return names, upload_values

    def _setup_controller(self, v, upload_values: dict) -> OuterLoopSetup | None:
        from cfindi.params.indi_set import ParamSet
        from cfindi.params.upload import upload

        m = self.mission
        if upload_values:
            rep = upload(v, ParamSet(upload_values, str(m.params)),
                         progress=lambda s: self._emit(-1, "", "info", "param " + s))
            self.report.upload = rep.to_dict()
        select_onboard_indi(v)
        if m.mode == "onboard":
            return None
        setup = build_outer_loop(self.gains, vehicle_name=m.vehicle, rate_hz=m.telemetry_rate_hz,
                                 thrust_map=m.thrust_map)
        self.report.thrust_map = setup.thrust_map.source
        self.report.gains = setup.label
        self._emit(-1, "", "info", f"offboard gains {setup.label}")
        return setup

    def _run(self) -> None:
        m = self.mission
        v = self._connect()
        names, upload_values = self._preflight(v)
        setup = self._setup_controller(v, upload_values)
        loop = ControlLoop(v, mode=m.mode, setup=setup, safety=m.safety,
                           rate_hz=m.telemetry_rate_hz, names=names, name=f"mission-{m.name}",
                           clock=self.clock)
        stream, ctrl = loop.stream, loop.ctrl
        extra = (v.telemetry.subscribe(m.log, m.telemetry_rate_hz, prefer_compact=False,
                                       name=f"mission-{m.name}-log") if m.log else None)
        meta = LogMeta(source="cfindi fly", vehicle={"name": m.vehicle, "uri": self.uri},
                       controller={"mode": m.mode, "gains": self.report.gains,
                                   "thrust_map": self.report.thrust_map},
                       params={k: v_ for k, v_ in upload_values.items()},
                       rate_hz=m.telemetry_rate_hz, extra={"mission": m.name})
        path = None if self.out_dir is None else self.out_dir / f"{m.name}_{m.mode}.csv"
        rec = FlightRecorder(path, stream, ctrl, meta, extra)
        self.flight = f = Flight(self, v, ctrl, loop.reference, rec)
        self._loop = loop
        ctrl.on_mode.connect(lambda mode: (self._emit(-1, "", "failsafe",
                                                      f"failsafe {mode.value}: {ctrl.safety.reason}"),
                                           rec.event(self.clock(), "failsafe", mode=mode.value,
                                                     reason=ctrl.safety.reason), self._wake.set()))
        v.link_lost.connect(self._on_link_lost)
        loop.start()
        for step in m.steps:
            if f.stopping:
                break
            self._run_step(f, step)
        if f.failsafe_active:
            self._await_failsafe(f)
        elif f.airborne:
            self._emit(-1, "", "info", "cancelled: landing")
            self._run_step(f, None)

    def _on_link_lost(self, reason: str) -> None:
        """Link thread: reconnect in the background so the failsafe landing can be commanded
        before the firmware's 2 s setpoint watchdog stops the motors."""
        self._emit(-1, "", "failsafe", f"link lost ({reason}): reconnecting")
        self._wake.set()
        self._reconnect = reconnect_in_background(
            self._vehicle, lambda kind, text: self._emit(-1, "", kind, text))

    def _emergency_land(self) -> None:
        """After an unexpected error while airborne: land on the reference (or estop if that
        fails too) rather than leaving the vehicle to the firmware's watchdog."""
        f = self.flight
        if f is None or not f.airborne or f.failsafe_active:
            return
        try:
            self._emit(-1, "", "failsafe", "error while airborne: landing")
            step_land(f, None)
        except Exception:  # noqa: BLE001
            _log.exception("landing after error failed: emergency stop")
            f.ctrl.request_estop()

    def _run_step(self, f: Flight, step) -> None:
        idx = -1 if step is None else step.index
        title = "land (cancel)" if step is None else step.title
        t_start = self.clock()
        self._emit(idx, title, "start", f"[{idx + 1}/{len(self.mission.steps)}] {title}")
        f.recorder.event(t_start, "step", index=idx, title=title)
        if step is None:
            wins = step_land(f, None)
        else:
            if step.type == "takeoff" and f.ctrl.mode == "offboard":
                f.ctrl.reset_metrics()
            wins = RUNNERS[step.type](f, step)
        sr = StepReport(idx, title, "land" if step is None else step.type,
                        t_start - self._t0, self.clock() - self._t0)
        if step is not None and step.criteria:
            self._evaluate(f, step, wins, sr)
        if f.failsafe_active:
            sr.message = f"failsafe: {f.ctrl.safety.reason}"
        self.report.steps.append(sr)
        verdict = "ok" if sr.passed else "FAIL"
        self._emit(idx, title, "done", f"[{idx + 1}/{len(self.mission.steps)}] {title}: {verdict}"
                   + "".join(f"\n    {r.criterion}: {r.detail}" for r in sr.results))

    def _evaluate(self, f: Flight, step, wins: list[Window], sr: StepReport) -> None:
        a = f.recorder.arrays()
        for w in wins:
            sel = (a["t_host"] >= w.t0) & (a["t_host"] <= w.t1)
            t, pos = a["t_host"][sel], a["pos"][sel]
            target = np.tile(np.asarray(w.target, float), (len(t), 1))
            start = pos[0] if len(pos) else None
            for c in step.criteria:
                r = evaluate(c, t, pos, target, start=start)
                if len(wins) > 1:
                    r = type(r)(f"{w.label}: {r.criterion}", r.passed, r.value, r.limit, r.detail)
                sr.results.append(r)
            if len(t):
                err = np.linalg.norm(pos - target, axis=1)
                key = w.label.replace(" ", "_")
                sr.figures[f"{key}.max_error_m"] = float(err.max())
                sr.figures[f"{key}.final_error_m"] = float(err[-1])
                truth = a["truth"][sel]
                if np.all(np.isfinite(truth)):
                    sr.figures[f"{key}.max_truth_error_m"] = float(
                        np.linalg.norm(truth - target, axis=1).max())

    def _await_failsafe(self, f: Flight) -> None:
        cfg = self.mission.safety
        self.report.status = "aborted"
        self.report.reason = f.ctrl.safety.reason
        self.clock.wait_for(lambda: f.ctrl.safety.mode in (Mode.STOPPED, Mode.ESTOP),
                            cfg.hover_s + 12.0, wake=self._wake)
        f.airborne = False

    def _finish(self) -> None:
        rep, f = self.report, self.flight
        if self._cancel.is_set() and rep.status == "completed":
            rep.status, rep.reason = "cancelled", "cancelled by the user"
        if f is not None:
            ctrl = f.ctrl
            if ctrl.safety.mode == Mode.ESTOP and rep.status == "completed":
                rep.status, rep.reason = "aborted", ctrl.safety.reason
            rep.failsafe_events = list(ctrl.safety.events)
            if rep.status == "aborted":
                rep.reason = ctrl.safety.reason
            if ctrl.mode == "offboard":
                rep.loop = ctrl.metrics().to_dict()
            # a vehicle shared with others (the GUI's) gets its log blocks back after the mission
            self._loop.close(stop_stream=not self._owns_vehicle)
            if f.recorder.extra is not None and not self._owns_vehicle:
                f.recorder.extra.stop()
            f.vehicle.link_lost.disconnect(self._on_link_lost)
            path = f.recorder.close()
            rep.log = "" if path is None else str(path)
            rep.summary = summarise(rep)
        if self._vehicle is not None:
            try:
                rep.link = self._vehicle.stats().to_dict()
            except Exception as exc:  # noqa: BLE001 - the report is kept without link figures
                _log.warning("link statistics unavailable for the report: %s", exc)
            reconnect = getattr(self, "_reconnect", None)
            if reconnect is not None:  # else it outlives the mission (with its cflib threads)
                reconnect.join(timeout=10.0)
            if self._owns_vehicle:
                if is_lockstep(self.clock):  # log closed: closing the link must not hold time
                    self.clock.leave()
                self._vehicle.close()
        if self.out_dir is not None:
            rep.write_json(self.out_dir / f"{self.mission.name}_{self.mission.mode}_report.json")
        if threading.current_thread() is threading.main_thread():
            self.save_plots()

    def save_plots(self) -> list[str]:
        """PNG plots into ``out_dir`` (Qt offscreen: call on the MAIN thread; ``run()`` does it
        itself when it runs there) and update the JSON report with their paths."""
        rep, f = self.report, self.flight
        if self.out_dir is None or f is None or rep.plots:
            return rep.plots
        try:
            rep.plots = save_plots(self.out_dir, f"{self.mission.name}_{self.mission.mode}",
                                   f.recorder.arrays(), rep.steps)
        except Exception as exc:  # noqa: BLE001 - a plot failure must not lose the report
            _log.warning("plots failed: %s", exc)
        rep.write_json(self.out_dir / f"{self.mission.name}_{self.mission.mode}_report.json")
        return rep.plots
