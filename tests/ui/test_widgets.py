"""Widgets drawn offscreen: curves appear where the data are, attitude and position views react."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tests.ui.pixels import color_mask, grab, widget_rect_in
from cfindi.ui.viewmodels import TelemetryStore
from cfindi.ui.widgets.attitude_indicator import GROUND, SKY, AttitudeIndicator
from cfindi.ui.widgets.position_view import PositionView
from cfindi.ui.widgets.scrolling_plot import COLORS, PlotRefresher, ScrollingPlot


@pytest.fixture
def store():
    st = TelemetryStore(seconds=30, rate_hz=100)
    t = np.arange(0, 20, 0.01)
    st.push_many("a", t, np.sin(2 * np.pi * 0.5 * t))
    st.push_many("b", t, 0.5 + 0 * t)
    return st


def test_scrolling_plot_draws_curve_pixels_only_after_refresh(qtbot, store):
    w = ScrollingPlot(store, title="test", window_s=5.0)
    qtbot.addWidget(w)
    w.resize(600, 350)
    w.show()
    w.add_channel("a")
    w.add_channel("b")
    x0, y0, x1, y1 = widget_rect_in(w, w.plot)

    def plot_area(img):
        img = img[y0:y1, x0:x1].copy()
        img[:110, :130] = 255  # blank the legend swatches
        return img

    before = plot_area(grab(w, "widget_plot_before"))
    assert color_mask(before, COLORS[0]).sum() == 0
    assert w.refresh() is True
    t, y = w.shown_data("a")
    assert t[0] >= 20 - 0.01 - 5.0 - 1e-9 and len(t) == pytest.approx(500, abs=2)
    after = plot_area(grab(w, "widget_plot_curves"))
    blue = color_mask(after, COLORS[0])
    orange = color_mask(after, COLORS[1])
    assert blue.sum() > 300, "sine curve not drawn"
    assert orange.sum() > 100, "constant curve not drawn"
    cols_blue = np.unique(np.nonzero(blue)[1])
    assert cols_blue.max() - cols_blue.min() > 0.6 * w.plot.width()  # spans the window
    # unchanged data -> no redraw work
    assert w.refresh() is False


def test_pause_freezes_and_cursor_reads_nearest_sample(qtbot, store):
    w = ScrollingPlot(store, window_s=5.0)
    qtbot.addWidget(w)
    w.add_channel("a")
    w.refresh()
    w.set_paused(True)
    store.push(25.0, {"a": 9.0})
    assert w.refresh() is False and w.shown_data("a")[0][-1] < 20.0
    vals = w.readout_at(-1.0)  # 1 s before the newest shown sample (t = 19.99)
    assert vals["a"] == pytest.approx(math.sin(2 * math.pi * 0.5 * 18.99), abs=1e-6)
    w.show_cursor(-1.0)
    assert "a=" in w.readout.text()
    w.set_paused(False)
    assert w.refresh() is True and w.shown_data("a")[1][-1] == 9.0


def test_refresher_timer_drives_redraws(qtbot, store):
    w = ScrollingPlot(store, window_s=5.0)
    qtbot.addWidget(w)
    w.add_channel("a")
    r = PlotRefresher(fps=50)
    r.add(w)
    calls = []
    r.add_callback(lambda: calls.append(1))
    r.start()
    qtbot.waitUntil(lambda: len(calls) >= 3, timeout=30000)
    r.stop()
    assert w.redraws >= 1


def test_attitude_indicator_horizon_moves_with_pitch_and_roll(qtbot):
    ai = AttitudeIndicator()
    qtbot.addWidget(ai)
    ai.resize(200, 200)
    ai.show()
    level = grab(ai, "widget_attitude_level")
    h = level.shape[0]
    assert color_mask(level[: h // 2 - 10], SKY.name()).mean() > color_mask(
        level[h // 2 + 10:], SKY.name()).mean()
    ai.set_attitude(0.0, math.radians(20), 0.0)  # nose up: more sky
    up = grab(ai, "widget_attitude_noseup")
    assert color_mask(up, SKY.name()).sum() > 1.3 * color_mask(level, SKY.name()).sum()
    ai.set_attitude(math.radians(30), 0.0, 0.0)  # right wing down: sky on the left goes down
    rolled = grab(ai, "widget_attitude_roll")
    left, right = rolled[:, : 200 // 3], rolled[:, 2 * 200 // 3:]
    assert color_mask(left, GROUND.name()).sum() < color_mask(right, GROUND.name()).sum()


def test_position_view_trail_and_setpoint(qtbot):
    pv = PositionView()
    qtbot.addWidget(pv)
    pv.resize(500, 400)
    pv.show()
    for i in range(100):
        a = i / 100 * 2 * math.pi
        pv.set_state(i * 0.01, 0.5 * math.cos(a), 0.5 * math.sin(a), 0.8, a)
    pv.set_setpoint(0.5, 0.0, 1.0)
    img = grab(pv, "widget_position")
    assert color_mask(img, "#56B4E9").sum() > 200  # trail circle
    assert color_mask(img, "#D55E00").sum() > 10   # setpoint marker
    assert pv.position == pytest.approx((0.5, -0.0314, 0.8), abs=2e-3)
    pv.set_state(2.0, float("nan"), 0, 0)  # ignored, no crash
    assert pv.position[2] == 0.8


def test_refresher_reports_a_failing_view_once_and_keeps_the_others(qtbot, store):
    w = ScrollingPlot(store, window_s=5.0)
    qtbot.addWidget(w)
    w.add_channel("a")
    r = PlotRefresher()
    errors = []
    r.on_error = lambda where, msg: errors.append((where, msg))
    r.add_callback(lambda: 1 / 0)
    r.add(w)
    r.tick()
    r.tick()
    assert errors == [("display", "ZeroDivisionError: division by zero")]
    assert w.redraws == 1  # the plot after the failing callback was still refreshed


def test_task_errors_and_failing_handlers_are_reported(qtbot):
    from cfindi.ui.tasks import TaskRunner

    tr = TaskRunner()
    failed = []
    tr.failed.connect(lambda name, msg, tb: failed.append((name, msg)))

    def boom(progress):
        progress(0.5, "half")
        raise ValueError("bad input")

    with qtbot.waitSignal(tr.failed, timeout=30000):
        assert tr.run("boom", boom)
    with qtbot.waitSignal(tr.failed, timeout=30000):
        tr.run("handler", lambda p: 1, on_done=lambda r: {}["missing"])
    assert failed[0] == ("boom", "ValueError: bad input")
    assert failed[1][0] == "handler" and "KeyError" in failed[1][1]
    tr.wait()


def test_cursor_readout_follows_the_mouse(qtbot, store):
    from PySide6 import QtCore

    w = ScrollingPlot(store, window_s=5.0)
    qtbot.addWidget(w)
    w.resize(600, 350)
    w.show()
    w.add_channel("a")
    w.refresh()
    qtbot.waitExposed(w)
    vp = w.plot.viewport()
    qtbot.mouseMove(vp, QtCore.QPoint(vp.width() // 2, vp.height() // 2))
    qtbot.mouseMove(vp, QtCore.QPoint(vp.width() // 2 + 5, vp.height() // 2))
    qtbot.waitUntil(lambda: w.readout.text().startswith("t="), timeout=30000)
    t_rel = float(w.readout.text().split()[0][2:])
    assert -5.0 < t_rel < 0.0 and "a=" in w.readout.text()
