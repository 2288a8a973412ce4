"""Interactive view of a list of ``cfindi.plotting.Panel`` (stacked pyqtgraph plots)."""
from __future__ import annotations

from collections.abc import Sequence

import pyqtgraph as pg
from PySide6 import QtWidgets

from cfindi.plotting import Panel, draw_panel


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
            draw_panel(p, panel)
            if self.plots:
                p.setXLink(self.plots[0])
            self.plots.append(p)
