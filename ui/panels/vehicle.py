"""Vehicle view: attitude indicator and top-down position view with setpoint and trail.

Reads the newest ``stateEstimate.*`` from the telemetry store on the plot timer; attitude goes
through ``cfindi.frames.fw_attitude_to_ned`` (the indicator is drawn in NED/FRD radians). The
position view shows the firmware world frame the vehicle reports (x, y; z up); the setpoint
is whatever the flight panel last commanded (``ctx.extras["setpoint_fw"]``, same frame).
"""
from __future__ import annotations

import math

from PySide6 import QtWidgets

from cfindi import frames
from cfindi.fw import link_names as N
from cfindi.ui.context import AppContext
from cfindi.ui.widgets.attitude_indicator import AttitudeIndicator
from cfindi.ui.widgets.position_view import PositionView


class VehiclePanel(QtWidgets.QWidget):
    """Attitude + position of the connected vehicle."""

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.ctx = ctx
        self.attitude = AttitudeIndicator()
        self.position = PositionView()
        self.readout = QtWidgets.QLabel("no state yet")
        clear = QtWidgets.QPushButton("Clear trail")
        clear.clicked.connect(self.position.clear_trail)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(self.attitude, 2)
        lay.addWidget(self.position, 3)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.readout, 1)
        row.addWidget(clear)
        lay.addLayout(row)
        self._last_t = float("-inf")
        self._setpoint = None
        ctx.refresher.add_callback(self.update_view)
        ctx.bridge.state_changed.connect(self._state_changed)

    def _state_changed(self, state: str, detail: str) -> None:
        if state == "connecting":  # a new connection: new time axis, no old trail or setpoint
            self.position.clear_trail()
            self.ctx.extras.pop("setpoint_fw", None)
            self._last_t = float("-inf")

    def update_view(self) -> None:
        """Pull the newest state from the store (called by the plot timer)."""
        st = self.ctx.store
        sp = self.ctx.extras.get("setpoint_fw")
        if sp is not None and sp != self._setpoint:
            self._setpoint = sp
            self.position.set_setpoint(*sp)
        vals = st.latest_many(N.POS + N.RPY)
        if len(vals) < 6 or st.t_last == self._last_t:
            return
        self._last_t = st.t_last
        roll_deg, pitch_deg, yaw_deg = (vals[n] for n in N.RPY)
        rpy = frames.fw_attitude_to_ned(roll_deg, pitch_deg, yaw_deg)
        self.attitude.set_attitude(float(rpy[0]), float(rpy[1]), float(rpy[2]))
        x, y, z = (vals[n] for n in N.POS)
        self.position.set_state(st.t_last, x, y, z, float(frames.deg2rad(yaw_deg)))
        self.readout.setText(f"x {x:+.2f}  y {y:+.2f}  z {z:+.2f} m   "
                             f"roll {roll_deg:+.1f}  pitch {pitch_deg:+.1f}  yaw {yaw_deg:+.1f} deg")
        if not all(math.isfinite(v) for v in vals.values()):
            self.readout.setText(self.readout.text() + "  (non-finite values received)")
