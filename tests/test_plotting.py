"""The offscreen PNG renderer draws curves (non-background pixels where the data is)."""
from __future__ import annotations

import numpy as np
from PySide6.QtGui import QImage

from cfindi.plotting import Curve, Panel, save_figure


def test_save_figure_draws_curve_pixels(tmp_path):
    t = np.linspace(0, 1, 200)
    path = save_figure(tmp_path / "f.png", [Panel([Curve(t, np.sin(6 * t), "sin", color="#D55E00")],
                                                  ylabel="y [m]")], title="test")
    img = QImage(str(path))
    assert img.width() == 1000 and img.height() > 200
    orange = 0
    for x in range(0, img.width(), 3):
        for y in range(0, img.height(), 3):
            c = img.pixelColor(x, y)
            if c.red() > 180 and 60 < c.green() < 140 and c.blue() < 60:
                orange += 1
    assert orange > 50, "curve colour not found in the PNG"


def test_save_figure_leaves_global_pyqtgraph_options_untouched(tmp_path):
    import pyqtgraph as pg

    before = {k: pg.getConfigOption(k) for k in ("antialias", "background", "foreground")}
    t = np.linspace(0, 1, 50)
    save_figure(tmp_path / "g.png", [Panel([Curve(t, t)])])
    assert {k: pg.getConfigOption(k) for k in before} == before
