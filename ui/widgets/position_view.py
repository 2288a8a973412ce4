"""Top-down position view: vehicle marker with heading, setpoint marker, trail, altitude bar.

Coordinates are the firmware world frame as the vehicle reports them (``stateEstimate.x/y`` [m],
x right, y up on screen, seen from above); z [m] up is shown in a side bar.
"""
from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6 import QtWidgets

from cfindi.ui.viewmodels.ring_buffer import RingBuffer


class PositionView(QtWidgets.QWidget):
    """Top-down x/y plot plus a z bar; feed it with :meth:`set_state` and :meth:`set_setpoint`."""

    def __init__(self, trail_points: int = 1500, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self._trail = RingBuffer(trail_points, width=3)
        self._trail_total = -1
        self.xy = pg.PlotWidget(background="w", title="top view (world x, y)")
        self.xy.setAspectLocked(True)
        self.xy.showGrid(x=True, y=True, alpha=0.3)
        self.xy.setLabel("bottom", "x [m]")
        self.xy.setLabel("left", "y [m]")
        self.xy.setRange(xRange=(-1, 1), yRange=(-1, 1))
        self.trail_item = self.xy.plot([], [], pen=pg.mkPen("#56B4E9", width=2))
        self.heading_item = self.xy.plot([], [], pen=pg.mkPen("#0072B2", width=3))
        self.vehicle_item = pg.ScatterPlotItem(size=14, brush=pg.mkBrush("#0072B2"), pen=None)
        self.setpoint_item = pg.ScatterPlotItem(size=16, symbol="+", brush=pg.mkBrush("#D55E00"),
                                                pen=pg.mkPen("#D55E00", width=2))
        self.xy.addItem(self.vehicle_item)
        self.xy.addItem(self.setpoint_item)
        self.z = pg.PlotWidget(background="w", title="z [m]")
        self.z.setMaximumWidth(110)
        self.z.hideAxis("bottom")
        self.z.setXRange(-1, 1)
        self.z.setYRange(0, 1.5)
        self.z_bar = pg.BarGraphItem(x=[0], height=[0], width=0.8, brush="#009E73")
        self.z_sp = pg.InfiniteLine(angle=0, pos=0, pen=pg.mkPen("#D55E00", width=2))
        self.z.addItem(self.z_bar)
        self.z.addItem(self.z_sp)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.xy, 1)
        lay.addWidget(self.z)
        self.position: tuple[float, float, float] | None = None
        self.setpoint: tuple[float, float, float] | None = None

    def set_state(self, t: float, x: float, y: float, z: float, yaw_ccw: float = 0.0) -> None:
        """Vehicle at ``(x, y, z)`` [m] with yaw [rad, counter-clockwise from +x as on screen]."""
        if not all(math.isfinite(v) for v in (x, y, z, yaw_ccw)):
            return
        self.position = (x, y, z)
        latest = self._trail.latest()
        if latest is None or np.hypot(*(latest[1][:2] - (x, y))) > 1e-3 or t - latest[0] > 0.2:
            self._trail.append(t, (x, y, z))
        self.vehicle_item.setData([x], [y])
        L = 0.15
        self.heading_item.setData([x, x + L * math.cos(yaw_ccw)], [y, y + L * math.sin(yaw_ccw)])
        self.z_bar.setOpts(height=[z])
        if self._trail.total != self._trail_total:
            _, v = self._trail.snapshot()
            self.trail_item.setData(v[:, 0], v[:, 1])
            self._trail_total = self._trail.total

    def set_setpoint(self, x: float, y: float, z: float) -> None:
        """Show the commanded position [m] (same frame as :meth:`set_state`)."""
        self.setpoint = (x, y, z)
        self.setpoint_item.setData([x], [y])
        self.z_sp.setPos(z)

    def clear_trail(self) -> None:
        """Forget the trail (e.g. on reconnect)."""
        self._trail.clear()
        self.trail_item.setData([], [])
