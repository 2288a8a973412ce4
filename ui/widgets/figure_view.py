"""Interactive view of a list of ``cfindi.plotting.Panel`` (stacked pyqtgraph plots)."""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from cfindi.plotting import COLORS, Panel


class FigureView(QtWidgets.QWidget):
    """Shows the panels of one figure; x axes are linked so zooming one zooms all."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.canvas = pg.GraphicsLayoutWidget()
        self.canvas.setBackground("w")
        self.title = QtWidgets.QLabel("")
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.title)
        lay.addWidget(self.canvas, 1)
        self.plots: list[pg.PlotItem] = []

    def show_figure(self, title: str, panels: Sequence[Panel]) -> None:
        """Replace the content with ``panels``."""
        self.canvas.clear()
        self.plots = []
        self.title.setText(title)
        for i, panel in enumerate(panels):
            p = self.canvas.addPlot(row=i, col=0, title=panel.title or None)
            p.showGrid(x=True, y=True, alpha=0.3)
            p.setLabel("bottom", panel.xlabel)
            if panel.ylabel:
                p.setLabel("left", panel.ylabel)
            if any(c.name for c in panel.curves):
                p.addLegend(offset=(-10, 10))
            for j, c in enumerate(panel.curves):
                color = c.color or COLORS[j % len(COLORS)]
                style = QtCore.Qt.PenStyle.DashLine if c.dashed else QtCore.Qt.PenStyle.SolidLine
                p.plot(np.asarray(c.x, float), np.asarray(c.y, float), name=c.name or None,
                       pen=pg.mkPen(color, width=c.width, style=style))
            for h in panel.hlines:
                p.addLine(y=h, pen=pg.mkPen("#888888", width=1, style=QtCore.Qt.PenStyle.DotLine))
            if self.plots:
                p.setXLink(self.plots[0])
            self.plots.append(p)
