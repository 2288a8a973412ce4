"""Interactive flight on one vehicle: take off, go to, hold, land, emergency stop — onboard
(firmware INDI outer loop tracks position setpoints) or offboard (the thesis outer loop on the
host at the telemetry rate, the firmware INDI inner loop tracks its attitude setpoints).

    s = FlightSession(vehicle, mode="offboard", gains="firmware_like")   # or a ThesisGains
    s.events.connect(print)                    # SessionEvent (worker / link threads)
    s.start()                                  # returns at once; a Command handle
    s.takeoff(0.5, 2.0).wait(10)               # Command.done is a threading.Event
    s.go_to((0.3, 0.0, -0.5), yaw=0.0, duration=2.0)    # world NED [m], yaw [rad NED]
    s.land(2.0).wait(10); s.close()
    s.emergency_stop()                         # any thread, never blocks, latched

Every method returns quickly (the caller may be a UI thread): commands are queued to the
session's worker thread, which runs the blocking parts (parameter writes, subscribing, arming) and
watches each command until it completes (``Command.done``, an ``events`` "done"/"failed"). A new
motion command supersedes the one in progress. The failsafes of :class:`~cfindi.offboard.
controller.FlightController` stay in charge (link loss, stale telemetry, geofence -> hover ->
land -> stop; e-stop wins over everything): a failsafe fails the command in progress and refuses
further motion commands.
"""
from __future__ import annotations

import logging
import math
import queue
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cfindi.errors import CfindiError, ConfigError
from cfindi.link.events import Signal
from cfindi.offboard.control_loop import (ControlLoop, OuterLoopSetup, build_outer_loop,
                                          reconnect_in_background, select_onboard_indi)
from cfindi.offboard.safety import Mode, SafetyConfig, offboard_heading_error
from cfindi.offboard.session_motion import MotionCommands
from cfindi.offboard.session_steps import (Command, SessionEvent, Verdict, checked_goto,
                                           failsafe_state, open_flight_log, refusal)

_log = logging.getLogger(__name__)
Vec3 = tuple[float, float, float]
_CLOSE = object()


class FlightSession(MotionCommands):
    """One interactive flight controller on a connected :class:`~cfindi.link.Vehicle`.

    Args:
        vehicle: connected vehicle (not closed by the session).
        mode: "offboard" (host thesis outer loop) or "onboard" (firmware INDI outer loop).
        gains: offboard gain-set name or :class:`~cfindi.control.gains.ThesisGains` (checked
            against the safe ranges here, ConfigError), None = ``firmware_like``.
        safety: failsafe limits (geofence, stale telemetry, ...).
        rate_hz: telemetry and outer-loop rate [Hz].
        settle_tol: distance [m] to the target at which a motion command counts as done;
        settle_s: time [s] allowed after the ramp to get there (else the command fails; the
            reference stays where it is).
        log_path: CSV path of the flight log (crash-safe, sidecar JSON with every session
            event), written from :meth:`start` until :meth:`close`; None = no log.
    """

    def __init__(self, vehicle: Any, mode: str = "offboard", *, gains: Any = None,
                 safety: SafetyConfig | None = None, rate_hz: float = 100.0,
                 vehicle_name: str = "cf21", thrust_map: Any = None, settle_tol: float = 0.05,
                 settle_s: float = 5.0, log_path: str | Path | None = None,
                 clock: Callable[[], float] | None = None) -> None:
        from cfindi.clock import as_clock
        from cfindi.control.gains import resolve_gains

        if mode not in ("offboard", "onboard"):
            raise ValueError(f"mode must be offboard or onboard, got {mode!r}")
        self.vehicle = vehicle
        self.mode = mode
        #: the checked gains requested (offboard); at the loop rate in ``setup.gains`` once started
        self.gains = resolve_gains(gains) if mode == "offboard" else None
        self.safety = safety or SafetyConfig()
        self.rate_hz = float(rate_hz)
        self.vehicle_name = vehicle_name
        self.thrust_map = thrust_map
        self.settle_tol, self.settle_s = float(settle_tol), float(settle_s)
        #: the vehicle's clock unless given (wall time, or a lockstep mock's sim time)
        self.clock = as_clock(clock if clock is not None else getattr(vehicle, "clock", None))
        self.log_path = None if log_path is None else Path(log_path)
        self._rec: Any = None  #: the flight log's FlightRecorder while the session runs
        self.events: Signal[SessionEvent] = Signal("session.events")
        self.state = "idle"
        self.setup: OuterLoopSetup | None = None
        self.loop: ControlLoop | None = None
        self.ground_z = 0.0
        self.airborne = False
        self._t0 = self.clock()
        self._q: queue.Queue = queue.Queue()
        #: the motion command in progress: (handle, completion check, what to do when it ends)
        self._pending: (tuple[Command, Callable[[float], Verdict], Callable[[bool], None]]
                        | None) = None
        self._estop = threading.Event()
        #: set when the controller stopped the motors (failsafe STOPPED or ESTOP)
        self.stopped = threading.Event()
        self._reconnect: threading.Thread | None = None
        self._started = False
        self._thread = threading.Thread(target=self._worker, name=f"flight-session-{mode}",
                                        daemon=True)
        self._thread.start()

    # -- public API (any thread, returns at once) ------------------------------------------------
    @property
    def controller(self) -> Any:
        """The running :class:`FlightController` (None before :meth:`start` completed)."""
        return None if self.loop is None else self.loop.ctrl

    @property
    def gains_label(self) -> str:
        """Which gains this session flies with ("onboard: firmware posCtrlIndi.*" in onboard)."""
        if self.mode == "onboard":
            return "onboard: the firmware's posCtrlIndi.* / ctrlINDI.* values"
        from cfindi.control.gains import describe_outer_gains

        return self.setup.label if self.setup is not None else describe_outer_gains(self.gains)

    def start(self) -> Command:
        """Select the firmware INDI, build the loop, subscribe telemetry, attach (queued)."""
        return self._submit("start", self._do_start, need_ready=False)

    def takeoff(self, height: float, duration: float, *, arm: bool = True) -> Command:
        """Climb to ``height`` [m] above the take-off point in ``duration`` [s] (arms first);
        during a landing: climb back from where the descent is."""
        if not (0.05 <= height <= 3.0 and math.isfinite(duration) and duration > 0):
            raise ConfigError(f"take-off height {height} m must be in [0.05, 3] m and the "
                              f"duration {duration} s > 0")
        if not self._started:
            self.start()
        return self._submit("takeoff", lambda c: self._do_takeoff(c, height, duration, arm))

    def go_to(self, pos_ned: Vec3, yaw: float | None = None, duration: float = 2.0) -> Command:
        """Ramp to ``pos_ned`` (world NED [m]) with heading ``yaw`` [rad NED] (None: keep) in
        ``duration`` [s] (0 = step). Refused outside the geofence, and offboard for a heading
        other than 0 (the firmware INDI discards the yaw of attitude setpoints)."""
        p = checked_goto(pos_ned, yaw, duration, self.safety)
        if self.mode == "offboard" and offboard_heading_error(yaw):
            raise ConfigError(f"go-to refused: {offboard_heading_error(yaw)}")
        return self._submit("go_to", lambda c: self._do_goto(c, p, yaw, duration))

    def hold(self) -> Command:
        """Stop where the reference is now and hold there."""
        return self._submit("hold", self._do_hold)

    def land(self, duration: float = 2.0) -> Command:
        """Descend to the take-off altitude in ``duration`` [s], then motors off."""
        return self._submit("land", lambda c: self._do_land(c, float(duration)))

    def emergency_stop(self) -> None:
        """Motors off now, latched (also when nothing was started). Never blocks or raises."""
        self._estop.set()
        ctrl = self.controller
        if ctrl is not None:
            ctrl.request_estop()
        else:
            self.vehicle.emergency_stop()
            self.stopped.set()  # no controller of ours: the vehicle's stop is all there is
        self._q.put(None)  # wake the worker: it fails the command in progress

    request_estop = emergency_stop  #: the FlightController / GUI e-stop spelling

    def cancel(self) -> Command:
        """The MissionRunner spelling (window close, Ctrl-C): land if flying, else nothing."""
        if self.airborne:
            return self.land()
        cmd = Command("cancel")
        cmd.finish(True, "not flying")
        return cmd

    def close(self, timeout: float = 15.0) -> None:
        """Land if airborne (nominal) or let a failsafe finish its landing, then detach, stop
        the telemetry stream and the worker (blocking up to ``timeout`` [s] per phase; call it
        from a worker, not a UI thread)."""
        ctrl = self.controller
        if ctrl is not None and ctrl.safety.mode in (Mode.HOVER, Mode.LAND):
            self.stopped.wait(timeout)  # the failsafe is landing: do not take it away
        elif self.airborne and self.state not in ("estop", "closed"):
            self.land().wait(timeout)
        self._q.put(_CLOSE)
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    # -- worker ------------------------------------------------------------------------------------
    def _emit(self, kind: str, text: str) -> None:
        now, rec = self.clock(), self._rec
        if rec is not None:
            rec.event(now, kind, text=text, state=self.state)
        self.events.emit(SessionEvent(kind, text, self.state, now - self._t0))

    def _set_state(self, state: str, text: str = "") -> None:
        if state != self.state:
            self.state = state
            self._emit("state", text or state)

    def _submit(self, name: str, fn: Callable[[Command], None], need_ready: bool = True) -> Command:
        cmd = Command(name)
        if self.state == "closed" or not self._thread.is_alive():
            cmd.finish(False, "session closed")
        else:
            self._q.put((cmd, fn, need_ready))
        return cmd

    def _worker(self) -> None:
        if getattr(self.clock, "lockstep", False):  # commands act at defined sim instants
            self.clock.participate()
        while True:
            # every 20 ms of the clock, or at once for a queued command
            self.clock.wait_for(lambda: not self._q.empty(), 0.02)
            try:
                item = self._q.get_nowait()
            except queue.Empty:
                item = None
            if item is _CLOSE:
                break
            if item is not None:
                self._execute(*item)
            self._watch()
        self._teardown()

    def _execute(self, cmd: Command, fn: Callable[[Command], None], need_ready: bool) -> None:
        why = refusal(self._estop.is_set(), self.controller, need_ready=need_ready,
                      ready=self.loop is not None, started=self._started)
        if why:
            cmd.finish(False, why)
            self._emit("failed", f"{cmd.name} refused: {why}")
            return
        if self._pending is not None and cmd.name != "start":
            old = self._pending[0]
            old.finish(False, f"superseded by {cmd.name}")
            self._emit("failed", f"{old.name}: {old.message}")
            self._pending = None
        try:
            fn(cmd)
        except (CfindiError, ValueError) as exc:
            cmd.finish(False, str(exc))
            self._emit("failed", f"{cmd.name} failed: {exc}")
        except Exception as exc:  # noqa: BLE001 - reported, the flight goes on under its failsafes
            _log.exception("session command %s", cmd.name)
            cmd.finish(False, f"{type(exc).__name__}: {exc}")
            self._emit("error", f"{cmd.name}: {type(exc).__name__}: {exc}")
        if cmd.done.is_set() and cmd.ok:
            self._emit("done", f"{cmd.name}: {cmd.message or 'done'}")

    def _watch(self) -> None:
        """Advance the command in progress; failsafe / e-stop fail it."""
        forced = failsafe_state(self._estop.is_set(), self.controller)
        if forced is not None:
            state, text, why, motors_stopped = forced
            self._set_state(state, text)
            if motors_stopped:
                self.airborne = False
            if self._pending is not None:
                cmd = self._pending[0]
                self._pending = None
                cmd.finish(False, f"{self.state}: {why}")
                self._emit("failed", f"{cmd.name}: {cmd.message}")
            return
        if self._pending is None:
            return
        cmd, check, after = self._pending
        verdict = check(self.clock())
        if verdict is None:
            return
        self._pending = None
        after(verdict is True)
        cmd.finish(verdict is True, "" if verdict is True else str(verdict))
        self._emit("done" if verdict is True else "failed", f"{cmd.name}: {cmd.message or 'done'}")

    def _teardown(self) -> None:
        loop = self.loop  # kept: the controller's metrics stay readable after close
        if loop is not None:
            loop.ctrl.on_mode.disconnect(self._on_mode)
            self.vehicle.link_lost.disconnect(self._on_link_lost)
            try:
                loop.close(stop_stream=True)
            except Exception:  # noqa: BLE001 - the link may be gone; nothing else to undo
                _log.exception("closing the control loop")
        if self._reconnect is not None:
            self._reconnect.join(timeout=10.0)
        if self._pending is not None:
            self._pending[0].finish(False, "session closed")
        self._set_state("closed")
        self._close_log()

    # -- callbacks (link / streamer threads) ---------------------------------------------------
    def _on_mode(self, mode: Mode) -> None:
        ctrl = self.controller
        why = "" if ctrl is None else ctrl.safety.reason
        self._emit("failsafe", f"failsafe {mode.value}: {why}")
        if mode in (Mode.STOPPED, Mode.ESTOP):
            self.stopped.set()
        self._q.put(None)

    def _on_link_lost(self, reason: str) -> None:
        self._emit("failsafe", f"link lost ({reason}): reconnecting")
        self._reconnect = reconnect_in_background(self.vehicle, self._emit)

    # -- command bodies (worker thread) ----------------------------------------------------------
    def _do_start(self, cmd: Command) -> None:
        if self._started:
            cmd.finish(True, "already started")
            return
        self._started = True
        self._set_state("starting", f"starting {self.mode} session")
        try:
            self._build_loop()
        except Exception:
            self._set_state("error", "the session could not start")
            raise
        self._set_state("ground", f"{self.mode} session ready (motors off)")
        cmd.finish(True, f"{self.mode} session ready")

    def _build_loop(self) -> None:
        select_onboard_indi(self.vehicle)
        if self.mode == "offboard":
            self.setup = build_outer_loop(self.gains, vehicle_name=self.vehicle_name,
                                          rate_hz=self.rate_hz, thrust_map=self.thrust_map)
            self._emit("info", f"offboard gains {self.setup.label}")
        loop = ControlLoop(self.vehicle, mode=self.mode, setup=self.setup, safety=self.safety,
                           rate_hz=self.rate_hz, name=f"session-{self.mode}", clock=self.clock)
        loop.ctrl.on_mode.connect(self._on_mode)
        self.vehicle.link_lost.connect(self._on_link_lost)
        try:
            if self.log_path is not None:
                self._rec = open_flight_log(self.log_path, loop, self)
            loop.start()
        except CfindiError:
            loop.ctrl.on_mode.disconnect(self._on_mode)
            self.vehicle.link_lost.disconnect(self._on_link_lost)
            loop.close(stop_stream=True)
            self._close_log()
            raise
        self.loop = loop

    def _close_log(self) -> None:
        rec, self._rec = self._rec, None
        if rec is not None:
            self._emit("info", f"flight log written: {rec.close()}")
