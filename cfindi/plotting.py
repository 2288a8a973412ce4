"""PNG figures rendered offscreen with pyqtgraph (shared by sim, estimation and analysis).

Why pyqtgraph and not matplotlib: the GUI already depends on pyqtgraph/Qt, so the CLI figures and
the live plots share one plotting stack and one look, and no second plotting library is installed.
Rendering uses Qt's ``offscreen`` platform when no display is present.

A figure is a list of :class:`Panel` stacked vertically; each panel holds :class:`Curve` objects.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

#: Colour cycle (colour-blind friendly, Okabe-Ito).
COLORS: tuple[str, ...] = (
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000",
)


@dataclass(frozen=True)
class Curve:
    """One line (or scatter when ``symbol`` is set) of a panel."""

    x: np.ndarray
    y: np.ndarray
    name: str = ""
    color: str | None = None
    dashed: bool = False
    symbol: str | None = None
    width: float = 2.0


@dataclass(frozen=True)
class Panel:
    """One plot of a figure: axis labels with units, curves, optional horizontal lines."""

    curves: Sequence[Curve]
    xlabel: str = "time [s]"
    ylabel: str = ""
    title: str = ""
    hlines: Sequence[float] = field(default_factory=tuple)


def _app():
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    import pyqtgraph as pg

    return pg.mkQApp()


def save_figure(path: str | Path, panels: Sequence[Panel], *, title: str = "",
                width: int = 1000, panel_height: int = 300) -> Path:
    """Render ``panels`` stacked vertically into a PNG at ``path`` and return the path."""
    _app()
    import pyqtgraph as pg
    import pyqtgraph.exporters as pge

    # Global pyqtgraph options are process-wide (the GUI shares them; some, like the axis
    # foreground, are read at paint time): set them only while this figure is built and exported.
    saved = {k: pg.getConfigOption(k) for k in ("antialias", "background", "foreground")}
    pg.setConfigOptions(antialias=True, background="w", foreground="k")
    path = Path(path)
    try:
        win = _build(pg, panels, title, width, panel_height)
        win.show()
        pg.QtWidgets.QApplication.processEvents()
        path.parent.mkdir(parents=True, exist_ok=True)
        exporter = pge.ImageExporter(win.scene())
        exporter.parameters()["width"] = width
        exporter.export(str(path))
        win.close()
        win.deleteLater()
    finally:
        pg.setConfigOptions(**saved)
    return path

def _build(pg, panels: Sequence[Panel], title: str, width: int, panel_height: int):
    """Create the GraphicsLayoutWidget holding ``panels`` (called with the figure's options set)."""
    win = pg.GraphicsLayoutWidget()
    win.resize(width, panel_height * max(len(panels), 1) + (40 if title else 0))
    if title:
        win.addLabel(title, row=0, col=0, size="13pt")
    for i, panel in enumerate(panels):
        draw_panel(win.addPlot(row=i + (1 if title else 0), col=0, title=panel.title or None), panel)
    return win


def draw_panel(plot, panel: Panel) -> None:
    """Draw ``panel`` (grid, axis labels, legend, curves, horizontal lines) into a pyqtgraph
    ``PlotItem``; used by the PNG figures and by the GUI's interactive figure view."""
    import pyqtgraph as pg

    plot.showGrid(x=True, y=True, alpha=0.3)
    plot.setLabel("bottom", panel.xlabel)
    if panel.ylabel:
        plot.setLabel("left", panel.ylabel)
    if any(c.name for c in panel.curves):
        plot.addLegend(offset=(-10, 10))
    for j, c in enumerate(panel.curves):
        color = c.color or COLORS[j % len(COLORS)]
        style = pg.QtCore.Qt.PenStyle.DashLine if c.dashed else pg.QtCore.Qt.PenStyle.SolidLine
        pen = None if c.symbol and c.width == 0 else pg.mkPen(color, width=c.width, style=style)
        plot.plot(np.asarray(c.x, dtype=float), np.asarray(c.y, dtype=float), pen=pen,
                  name=c.name or None, symbol=c.symbol, symbolBrush=color if c.symbol else None,
                  symbolPen=None, symbolSize=5)
    for h in panel.hlines:
        plot.addLine(y=h, pen=pg.mkPen("#888888", width=1, style=pg.QtCore.Qt.PenStyle.DotLine))
