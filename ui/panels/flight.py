"""Flight panel: arm, take-off, land, go-to and position steps, INDI mode, missions.

Every button calls `cfindi.link.Vehicle` (high-level commander, firmware onboard INDI) in a
worker; positions are typed in the firmware world frame shown by the vehicle view (x, y, z up)
and converted to the link's NED with ``cfindi.frames.enu_to_ned``. Missions are loaded with
``cfindi.mission.load_mission`` (validated before anything is sent) and run by the mission
runner in a worker with progress; see :mod:`ui.panels.mission_box`.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from PySide6 import QtWidgets

from cfindi import frames
from cfindi.fw import link_names as N
from ui.context import AppContext


def _spin(lo: float, hi: float, val: float, suffix: str, step: float = 0.1) -> QtWidgets.QDoubleSpinBox:
    s = QtWidgets.QDoubleSpinBox()
    s.setRange(lo, hi)
    s.setDecimals(2)
    s.setSingleStep(step)
    s.setValue(val)
    s.setSuffix(suffix)
    return s


class FlightPanel(QtWidgets.QWidget):
    """Manual flight commands and the mission runner box."""

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.ctx = ctx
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
        self.step = _spin(0.05, 2.0, 0.25, " m", 0.05)
        self.mode = QtWidgets.QComboBox()
        self.mode.addItem("onboard INDI (firmware outer loop)", "onboard")
        self.mode.addItem("offboard INDI (host outer loop)", "offboard")
        self.select_indi_btn = QtWidgets.QPushButton("Select INDI on board (stabilizer.controller = 3)")
        ctx.extras["mode_box"] = self.mode
        self.status = QtWidgets.QLabel("")
        self.status.setWordWrap(True)

        basic = QtWidgets.QGroupBox("Commands (high-level commander)")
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
        f.addWidget(self.goto_btn, 2, 0, 1, 4)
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
        note = QtWidgets.QLabel("The mode applies to missions and to the take-off → go-to flight. "
                                "Take off / Land / Go to / steps fly the firmware INDI through "
                                "the high-level commander (onboard).")
        note.setWordWrap(True)
        m.addWidget(note)
        m.addWidget(self.select_indi_btn)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(basic)
        lay.addWidget(goto)
        lay.addWidget(mode)
        try:
            from ui.panels.mission_box import MissionBox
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
        self.select_indi_btn.clicked.connect(self.select_indi_clicked)
        self.quick_btn.clicked.connect(self.quick_flight_clicked)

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

    # ---- commands ---------------------------------------------------------------------------
    def takeoff_clicked(self) -> None:
        """HL take-off to the height field in the duration field."""
        h, d = self.height.value(), self.duration.value()
        x, y, _ = self.current_position()
        self._run("takeoff", lambda v: v.takeoff(h, d), setpoint=(x, y, h))

    def land_clicked(self) -> None:
        """HL landing in the duration field."""
        d = self.duration.value()
        x, y, _ = self.current_position()
        self._run("land", lambda v: v.land(d), setpoint=(x, y, 0.0))

    def goto_clicked(self) -> None:
        """HL go_to the (x, y, z, yaw) fields."""
        target = (self.gx.value(), self.gy.value(), self.gz.value())
        self._goto(target)

    def _goto(self, target_fw: tuple[float, float, float]) -> None:
        pos_ned = frames.enu_to_ned(np.asarray(target_fw))
        # the yaw field is in the firmware's convention (stateEstimate.yaw, deg, CCW) -> NED rad
        yaw_ned = float(frames.fw_attitude_to_ned(0.0, 0.0, self.gyaw.value())[2])
        d = self.duration.value()
        self._run("go_to", lambda v: v.go_to(tuple(pos_ned), yaw_ned, d), setpoint=target_fw)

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
