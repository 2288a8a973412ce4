"""Top-down view of several vehicles: one marker, name label and trail each, coloured by state.

Coordinates are the firmware world frame (x, y [m] as ``stateEstimate`` reports them, seen
from above), the same as :class:`cfindi.ui.widgets.position_view.PositionView`; the panel
converts from NED with ``cfindi.frames``.
"""
from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6 import QtWidgets

from cfindi.ui.viewmodels.ring_buffer import RingBuffer

#: marker colour per displayed phase (Okabe-Ito); anything else is grey
PHASE_COLOURS = {"flying": "#0072B2", "held": "#E69F00", "landing": "#56B4E9",
                 "failsafe": "#D55E00", "estop": "#CC0000", "completed": "#009E73"}
#: trail colour per vehicle, none of them close to a marker colour above
TRAIL_COLOURS = ("#CC79A7", "#000000", "#F0E442", "#7F3C8D", "#80BA5A", "#E73F74", "#B497E7",
                 "#A0522D")


class _Track:
    def __init__(self, plot: pg.PlotWidget, name: str, colour: str, points: int) -> None:
        self.trail = RingBuffer(points, width=2)
        self.trail_item = plot.plot([], [], pen=pg.mkPen(colour, width=2))
        self.marker = pg.ScatterPlotItem(size=14, pen=None, brush=pg.mkBrush("#888888"))
        self.label = pg.TextItem(name, anchor=(0.5, 1.3), color="#222222")
        plot.addItem(self.marker)
        plot.addItem(self.label)
        self.xy: tuple[float, float] | None = None
        self.phase = ""


class SwarmView(QtWidgets.QWidget):
    """Feed with :meth:`set_vehicle` (one call per vehicle per refresh)."""

    def __init__(self, trail_points: int = 1500, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.plot = pg.PlotWidget(background="w", title="swarm top view (world x, y)")
        self.plot.setAspectLocked(True)
        self.plot.showGrid(x=True, y=True, alpha=0.3)
        self.plot.setLabel("bottom", "x [m]")
        self.plot.setLabel("left", "y [m]")
        self.plot.setRange(xRange=(-1.5, 1.5), yRange=(-1.5, 1.5))
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.plot)
        self._points = trail_points
        self.tracks: dict[str, _Track] = {}

    def set_vehicle(self, name: str, t: float, x: float | None, y: float | None,
                    phase: str) -> None:
        """Vehicle ``name`` at ``(x, y)`` [m] (None: position unknown) at ``t`` [s]."""
        tr = self.tracks.get(name)
        if tr is None:
            tr = self.tracks[name] = _Track(self.plot, name,
                                            TRAIL_COLOURS[len(self.tracks) % len(TRAIL_COLOURS)],
                                            self._points)
        if phase != tr.phase:
            tr.phase = phase
            tr.marker.setBrush(pg.mkBrush(PHASE_COLOURS.get(phase, "#888888")))
            tr.label.setText(f"{name} ({phase})")
        if x is None or y is None or not (math.isfinite(x) and math.isfinite(y)):
            return
        tr.xy = (x, y)
        tr.marker.setData([x], [y])
        tr.label.setPos(x, y)
        last = tr.trail.latest()
        if last is None or float(np.hypot(*(last[1] - (x, y)))) > 1e-3:
            tr.trail.append(t, (x, y))
            _, v = tr.trail.snapshot()
            tr.trail_item.setData(v[:, 0], v[:, 1])

    def trail_length(self, name: str) -> float:
        """Length of ``name``'s trail [m] (0 if unknown)."""
        tr = self.tracks.get(name)
        if tr is None or len(tr.trail) < 2:
            return 0.0
        _, v = tr.trail.snapshot()
        return float(np.sum(np.hypot(*np.diff(v, axis=0).T)))

    def clear(self) -> None:
        """Forget every vehicle (a new swarm run)."""
        for tr in self.tracks.values():
            for item in (tr.trail_item, tr.marker, tr.label):
                self.plot.removeItem(item)
        self.tracks.clear()
