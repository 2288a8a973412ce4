"""Flight panel: arm, take-off, land, go-to and position steps, INDI mode, missions.

Take-off / go-to / steps / land fly through a :class:`cfindi.offboard.session.FlightSession` in
the mode of the mode box: **offboard** = the thesis outer loop on the host (100 Hz, the offboard
gains applied in the INDI panel), **onboard** = position setpoints to the firmware INDI outer
loop. Session methods return at once (its worker thread does the flying); its events reach the
UI thread through the bridge. One flight session per flight: created at take-off, closed (in a
worker) once landed, e-stopped or finished by a failsafe; the mode box is locked meanwhile and
missions are refused. While it flies it is the UI session's ``mission`` (disconnect refused,
e-stop and window close handled as for a mission). Arm / disarm / select INDI call
`cfindi.link.Vehicle` in a worker. Positions are typed in the firmware world frame shown by the
vehicle view (x, y, z up) and converted to the link's NED with ``cfindi.frames.enu_to_ned``.
Missions: :mod:`cfindi.ui.panels.mission_box`.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from PySide6 import QtCore, QtWidgets

from cfindi import frames
from cfindi.errors import CfindiError
from cfindi.fw import link_names as N
from cfindi.offboard.safety import SafetyConfig
from cfindi.ui.context import AppContext, default_out_dir, fresh_path


def _spin(lo: float, hi: float, val: float, suffix: str, step: float = 0.1) -> QtWidgets.QDoubleSpinBox:
    s = QtWidgets.QDoubleSpinBox()
    s.setRange(lo, hi)
    s.setDecimals(2)
    s.setSingleStep(step)
    s.setValue(val)
    s.setSuffix(suffix)
    return s


class FlightPanel(QtWidgets.QWidget):
    """Manual flight commands (a flight session) and the mission runner box."""

    session_event = QtCore.Signal(object)    #: cfindi.offboard.session.SessionEvent (UI thread)
    flight_finished = QtCore.Signal(object)  #: the FlightSession, after it was closed

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.ctx = ctx
        self.flight: Any = None   #: the FlightSession of the flight in progress (or closing)
        self.last_flight: Any = None  #: the last closed one (its controller keeps its metrics)
        self._closing = False
        self._after_close: Any = None  #: a take-off clicked while the last flight was closing
        self._last_cmd: Any = None  #: the last Command queued to the flight session
        #: failsafe limits of interactive flights (cfindi.offboard.safety defaults)
        self.safety = SafetyConfig()
        self.arm_btn = QtWidgets.QPushButton("Arm")
        self.disarm_btn = QtWidgets.QPushButton("Disarm")
        self.height = _spin(0.1, 3.0, 0.5, " m")
        self.duration = _spin(0.5, 10.0, 2.0, " s", 0.5)
        self.takeoff_btn = QtWidgets.QPushButton("Take off")
        self.land_btn = QtWidgets.QPushButton("Land")
        self.gx, self.gy = _spin(-5, 5, 0.0, " m"), _spin(-5, 5, 0.0, " m")
        self.gz = _spin(0.1, 3.0, 0.5, " m")
        self.gyaw = _spin(-180, 180, 0.0, " °", 5.0)
        self.goto_btn = QtWidgets.QPushButton("Go to")
        self.hold_btn = QtWidgets.QPushButton("Hold here")
        self.hold_btn.setToolTip("stop a go-to where the reference is now and hold there")
        self.step = _spin(0.05, 2.0, 0.25, " m", 0.05)
        self.mode = QtWidgets.QComboBox()
        self.mode.addItem("onboard INDI (firmware outer loop)", "onboard")
        self.mode.addItem("offboard INDI (host outer loop)", "offboard")
        self.select_indi_btn = QtWidgets.QPushButton("Select INDI on board (stabilizer.controller = 3)")
        ctx.extras["mode_box"] = self.mode
        self.status = QtWidgets.QLabel("")
        self.status.setWordWrap(True)

        basic = QtWidgets.QGroupBox("Commands (flight session in the INDI mode below)")
        g = QtWidgets.QGridLayout(basic)
        g.addWidget(self.arm_btn, 0, 0)
        g.addWidget(self.disarm_btn, 0, 1)
        g.addWidget(QtWidgets.QLabel("height"), 1, 0)
        g.addWidget(self.height, 1, 1)
        g.addWidget(QtWidgets.QLabel("duration"), 2, 0)
        g.addWidget(self.duration, 2, 1)
        g.addWidget(self.takeoff_btn, 3, 0)
        g.addWidget(self.land_btn, 3, 1)
        goto = QtWidgets.QGroupBox("Go to / position steps (world x, y, z up; as the vehicle view)")
        f = QtWidgets.QGridLayout(goto)
        for i, (lbl, w) in enumerate((("x", self.gx), ("y", self.gy), ("z", self.gz), ("yaw", self.gyaw))):
            f.addWidget(QtWidgets.QLabel(lbl), i // 2, 2 * (i % 2))
            f.addWidget(w, i // 2, 2 * (i % 2) + 1)
        f.addWidget(self.goto_btn, 2, 0, 1, 3)
        f.addWidget(self.hold_btn, 2, 3)
        self.quick_btn = QtWidgets.QPushButton("Fly take-off → go-to → hover → land (INDI mode below)")
        self.quick_btn.setToolTip("a mission built from these fields, flown by the mission runner in "
                                  "the selected mode (the way to fly offboard INDI by hand)")
        self.hold = _spin(0.5, 30.0, 2.0, " s hold", 0.5)
        f.addWidget(self.quick_btn, 6, 0, 1, 3)
        f.addWidget(self.hold, 6, 3)
        f.addWidget(QtWidgets.QLabel("step"), 3, 0)
        f.addWidget(self.step, 3, 1)
        self.step_btns: dict[str, QtWidgets.QPushButton] = {}
        for k, key in enumerate(("+x", "-x", "+y", "-y", "+z", "-z")):
            b = QtWidgets.QPushButton(key)
            b.clicked.connect(lambda _=False, key=key: self.step_clicked(key))
            self.step_btns[key] = b
            f.addWidget(b, 4 + k // 3, k % 3)
        mode = QtWidgets.QGroupBox("INDI mode")
        m = QtWidgets.QVBoxLayout(mode)
        m.addWidget(self.mode)
        note = QtWidgets.QLabel("Take off / Go to / steps / Land and missions fly in this mode: "
                                "offboard = host outer loop with the INDI panel's offboard gains, "
                                "onboard = the firmware INDI outer loop. Locked while flying.")
        note.setWordWrap(True)
        m.addWidget(note)
        m.addWidget(self.select_indi_btn)
        self.log_box = QtWidgets.QCheckBox("flight log to")
        self.log_box.setChecked(True)
        self.log_box.setToolTip("every take-off .. landing writes a crash-safe flight log "
                                "(CSV + JSON sidecar with the session's events)")
        self.log_dir = QtWidgets.QLineEdit(str(default_out_dir("flights")))
        log_row = QtWidgets.QHBoxLayout()
        log_row.addWidget(self.log_box)
        log_row.addWidget(self.log_dir, 1)
        m.addLayout(log_row)
        self.gains_used = QtWidgets.QLabel("")
        self.gains_used.setObjectName("gainsUsed")
        self.gains_used.setWordWrap(True)
        m.addWidget(self.gains_used)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(basic)
        lay.addWidget(goto)
        lay.addWidget(mode)
        try:
            from cfindi.ui.panels.mission_box import MissionBox
        except ModuleNotFoundError:
            self.mission_box = None
        else:
            self.mission_box = MissionBox(ctx, self.mode)
            ctx.extras["mission_box"] = self.mission_box
            lay.addWidget(self.mission_box)
        lay.addWidget(self.status)
        lay.addStretch(1)

        self.arm_btn.clicked.connect(lambda: self._run("arm", lambda v: v.arm()))
        self.disarm_btn.clicked.connect(lambda: self._run("disarm", lambda v: v.disarm()))
        self.takeoff_btn.clicked.connect(self.takeoff_clicked)
        self.land_btn.clicked.connect(self.land_clicked)
        self.goto_btn.clicked.connect(self.goto_clicked)
        self.hold_btn.clicked.connect(lambda: self._command("hold", lambda fs: fs.hold()))
        self.select_indi_btn.clicked.connect(self.select_indi_clicked)
        self.quick_btn.clicked.connect(self.quick_flight_clicked)
        self.session_event.connect(self._on_session_event)
        if self.mission_box is not None:
            self.mission_box.finished.connect(self._mission_finished)

    # ---- helpers ----------------------------------------------------------------------------
    def _run(self, name: str, fn: Any, setpoint: tuple[float, float, float] | None = None) -> None:
        """Run ``fn(vehicle)`` in a worker; show the outcome; errors go to the user."""
        try:
            session = self.ctx.require_session()
        except Exception as exc:  # noqa: BLE001 - shown
            self.ctx.bridge.report_error(name, str(exc))
            return
        self.status.setText(f"{name} ...")

        def done(_: object) -> None:
            self.status.setText(f"{name}: sent")
            if setpoint is not None:
                self.ctx.extras["setpoint_fw"] = setpoint
            self.ctx.bridge.log(f"{name}: sent")

        self.ctx.tasks.run(name, lambda p: fn(session.vehicle), on_done=done,
                           on_error=lambda m: self.status.setText(f"{name} failed: {m}"))

    def current_position(self) -> tuple[float, float, float]:
        """Newest reported position, firmware world frame [m] (zeros before any telemetry)."""
        vals = self.ctx.store.latest_many(N.POS)
        return tuple(vals.get(n, 0.0) for n in N.POS)  # type: ignore[return-value]

    # ---- the flight session ------------------------------------------------------------------
    def _flight(self, name: str, create: bool = False) -> Any:
        """The flight session for a command (a new one in the box's mode if ``create``), or
        None after telling the user why not."""
        from cfindi.offboard.session import FlightSession

        try:
            session = self.ctx.require_session()
            if session.mission is not None and session.mission is not self.flight:
                raise CfindiError("a mission is running: cancel it first")
            if self._closing:
                raise CfindiError("the last flight is still being closed: try again")
            if self.flight is None:
                if not create:
                    raise CfindiError("not flying: take off first")
                mode = self.mode.currentData()
                gains = self.ctx.extras.get("offboard_gains") if mode == "offboard" else None
                log = (fresh_path(self.log_dir.text().strip(), f"flight-{mode}", ".csv")
                       if self.log_box.isChecked() else None)
                fs = FlightSession(session.vehicle, mode, gains=gains, safety=self.safety,
                                   log_path=log)
                self.ctx.bridge.forward(fs.events, self.session_event.emit)
                self.flight = session.mission = fs
                self._lock_controls(True)
                self.gains_used.setText(f"flying {mode}: {fs.gains_label}")
            return self.flight
        except (CfindiError, ValueError) as exc:
            self.ctx.bridge.report_error(name, str(exc))
            self.status.setText(f"{name} refused: {exc}")
            return None

    def _command(self, name: str, call: Any, setpoint: tuple[float, float, float] | None = None,
                 create: bool = False) -> Any:
        """Queue ``call(flight_session)`` (returns a Command at once); show refusals."""
        fs = self._flight(name, create)
        if fs is None:
            return None
        try:
            cmd = call(fs)
        except (CfindiError, ValueError) as exc:  # argument checks: nothing was queued
            self.ctx.bridge.report_error(name, str(exc))
            self.status.setText(f"{name} refused: {exc}")
            return None
        if setpoint is not None:
            self.ctx.extras["setpoint_fw"] = setpoint
        self.status.setText(f"{name} ({fs.mode}) …")
        self._last_cmd = cmd
        return cmd

    def _lock_controls(self, flying: bool) -> None:
        self.mode.setEnabled(not flying)
        self.quick_btn.setEnabled(not flying)
        if self.mission_box is not None:
            self.mission_box.run_btn.setEnabled(not flying)

    def _on_session_event(self, ev: Any) -> None:
        """UI thread: show a flight-session event; close the session when the flight is over."""
        self.status.setText(f"{ev.state}: {ev.text}")
        self.ctx.bridge.log(f"flight [{ev.t:6.2f} s] {ev.kind}: {ev.text}")
        expected = "superseded" in ev.text or "emergency stop requested" in ev.text  # user's doing
        if ev.kind in ("failsafe", "error", "failed") and not expected:
            self.ctx.bridge.report_error("flight", ev.text)
        fs, last = self.flight, self._last_cmd
        # over when the session is (now) landed/stopped and no command of ours is still queued
        # (a take-off clicked just as it landed flies on in the same session)
        if fs is not None and fs.state in ("landed", "estop", "failsafe", "error") \
                and (last is None or last.done.is_set()):
            self._end_flight()

    def _end_flight(self) -> None:
        """Close the flight session in a worker (a failsafe first finishes its landing)."""
        fs = self.flight
        if fs is None or self._closing:
            return
        self._closing = True
        self.ctx.tasks.run("flight-close", lambda p: (fs.close(), fs)[1], on_done=self._closed,
                           on_error=lambda m: self._closed(fs))

    def _closed(self, fs: Any) -> None:
        session = self.ctx.session
        if session is not None and session.mission is fs:
            session.mission = None
        self.flight, self.last_flight, self._closing, self._last_cmd = None, fs, False, None
        self._lock_controls(False)
        ctrl = fs.controller
        loop = "" if ctrl is None or fs.mode != "offboard" else \
            f"; host loop {ctrl.metrics().steps} steps at {ctrl.metrics().rate_hz:.0f} Hz"
        log = "" if fs.log_path is None else f"; log {fs.log_path}"
        self.gains_used.setText(f"last flight ({fs.mode}, {fs.state}): {fs.gains_label}{loop}{log}")
        self.flight_finished.emit(fs)
        again, self._after_close = self._after_close, None
        if again is not None:
            again()

    def _mission_finished(self, report: Any) -> None:
        gains = report.gains if report.mode == "offboard" else "the firmware's posCtrlIndi.*"
        self.gains_used.setText(f"last mission ({report.mode}, {report.status}): {gains}")

    def shutdown(self) -> None:
        """Window close: land a flight in progress and close its session (blocking)."""
        fs, self.flight = self.flight, None
        if fs is not None:
            fs.close(timeout=10.0)
            if self.ctx.session is not None and self.ctx.session.mission is fs:
                self.ctx.session.mission = None

    # ---- commands ---------------------------------------------------------------------------
    def takeoff_clicked(self) -> None:
        """Take off to the height field in the duration field (a new flight session)."""
        if self._closing:  # the landed flight's session is closing (milliseconds): then take off
            self._after_close = self.takeoff_clicked
            self.status.setText("take-off: after the last flight is closed …")
            return
        h, d = self.height.value(), self.duration.value()
        x, y, _ = self.current_position()
        self._command("takeoff", lambda fs: fs.takeoff(h, d), setpoint=(x, y, h), create=True)

    def land_clicked(self) -> None:
        """Land in the duration field (motors off at the end; the session then closes)."""
        d = self.duration.value()
        x, y, _ = self.current_position()
        self._command("land", lambda fs: fs.land(d), setpoint=(x, y, 0.0))

    def goto_clicked(self) -> None:
        """Go to the (x, y, z, yaw) fields in the duration field."""
        target = (self.gx.value(), self.gy.value(), self.gz.value())
        self._goto(target)

    def _goto(self, target_fw: tuple[float, float, float]) -> None:
        pos_ned = frames.enu_to_ned(np.asarray(target_fw))
        # the yaw field is in the firmware's convention (stateEstimate.yaw, deg, CCW) -> NED rad
        yaw_ned = float(frames.fw_attitude_to_ned(0.0, 0.0, self.gyaw.value())[2])
        d = self.duration.value()
        self._command("go_to", lambda fs: fs.go_to(tuple(pos_ned), yaw_ned, d), setpoint=target_fw)

    def step_clicked(self, key: str) -> None:
        """Position step of the step size along one axis from the last setpoint."""
        base = self.ctx.extras.get("setpoint_fw") or self.current_position()
        axis = "xyz".index(key[1])
        target = list(base)
        target[axis] += self.step.value() * (1.0 if key[0] == "+" else -1.0)
        self.gx.setValue(target[0])
        self.gy.setValue(target[1])
        self.gz.setValue(max(target[2], 0.1))
        self._goto((self.gx.value(), self.gy.value(), self.gz.value()))

    def quick_flight_mission(self) -> Any:
        """The take-off / go-to / hover / land mission of the panel's fields (validated)."""
        from cfindi.mission import mission_from_dict

        target = frames.enu_to_ned(np.asarray((self.gx.value(), self.gy.value(), self.gz.value())))
        yaw = float(frames.fw_attitude_to_ned(0.0, 0.0, self.gyaw.value())[2])
        d = self.duration.value()
        return mission_from_dict({
            "mission": {"name": "gui_goto", "mode": self.mode.currentData()},
            "steps": [{"type": "arm"},
                      {"type": "takeoff", "height": self.height.value(), "duration": d},
                      {"type": "goto", "pos_ned": [float(v) for v in target], "yaw": yaw,
                       "duration": d, "ramp": d},
                      {"type": "hover", "duration": self.hold.value()},
                      {"type": "land", "duration": d}]}, source="flight panel")

    def quick_flight_clicked(self) -> None:
        """Fly :meth:`quick_flight_mission` with the mission box (progress and report there)."""
        if self.mission_box is None:
            self.ctx.bridge.report_error("flight", "the mission runner is not available")
            return
        try:
            mission = self.quick_flight_mission()
        except Exception as exc:  # noqa: BLE001 - ConfigError etc.: shown, nothing sent
            self.ctx.bridge.report_error("flight", str(exc))
            return
        self.ctx.extras["setpoint_fw"] = (self.gx.value(), self.gy.value(), self.gz.value())
        self.mission_box.run_mission(mission)

    def select_indi_clicked(self) -> None:
        """Write ``stabilizer.controller = 3`` (read back by the link)."""
        self._run("select INDI", lambda v: v.params.set(N.CONTROLLER, N.CONTROLLER_INDI))
