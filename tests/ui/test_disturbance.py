"""Disturbance panel: injection on the mock over the link; Fig 4-2 analysis of a simulated log."""
from __future__ import annotations

import pytest
from PySide6 import QtCore

from tests.analysis.test_disturbance import _fly
from tests.ui.conftest import connect
from tests.ui.pixels import color_mask, grab, widget_rect_in

LEFT = QtCore.Qt.MouseButton.LeftButton


def _onboard(mock_cf, name):
    return mock_cf.server.call(lambda: mock_cf.core.params.get(name))


def test_attach_remove_mass_and_wind_on_the_mock(qtbot, window, mock_cf):
    win = window
    connect(qtbot, win, mock_cf.uri)
    dp = win.panels["DisturbancePanel"]
    dp.mass.setValue(5.0)
    qtbot.mouseClick(dp.attach_btn, LEFT)
    qtbot.waitUntil(lambda: _onboard(mock_cf, "sim.addMass") == pytest.approx(0.005), timeout=30000)
    dp.wind[0].setValue(1.0)
    qtbot.mouseClick(dp.wind_btn, LEFT)
    qtbot.waitUntil(lambda: _onboard(mock_cf, "sim.windX") == pytest.approx(1.0), timeout=30000)
    qtbot.mouseClick(dp.remove_btn, LEFT)
    qtbot.mouseClick(dp.calm_btn, LEFT)
    qtbot.waitUntil(lambda: _onboard(mock_cf, "sim.addMass") == 0.0
                    and _onboard(mock_cf, "sim.windX") == 0.0, timeout=30000)
    assert "sim.addMass = 0.005" in win.console.plain_text()
    assert not win.test_errors, win.test_errors


def test_fig_4_2_overlay_and_error_number(qtbot, window, tmp_path):
    win = window
    log = _fly("thesis-indi", "thesis", tmp_path / "dist.csv")
    dp = win.panels["DisturbancePanel"]
    win.show_dock("Disturbance")
    dp.path.setText(str(log))
    with qtbot.waitSignal(dp.analysed, timeout=30000) as blocker:
        qtbot.mouseClick(dp.analyse_btn, LEFT)
    res = blocker.args[0]
    assert [e.kind for e in res.events] == ["attach", "detach"]
    assert "NRMSE" in dp.result_lbl.text() and f"{100 * res.nrmse:.1f} %" in dp.result_lbl.text()
    x0, y0, x1, y1 = widget_rect_in(win, dp.figure.canvas)
    img = grab(win, "disturbance_fig_4_2")[y0:y1, x0:x1].copy()
    img[:90, -280:] = 255  # legend
    assert color_mask(img, "#0072B2").sum() > 150   # measured, filtered
    assert color_mask(img, "#D55E00").sum() > 80    # predicted (dashed)
    assert not win.test_errors, win.test_errors


def test_injection_without_connection_is_refused(qtbot, window):
    dp = window.panels["DisturbancePanel"]
    qtbot.mouseClick(dp.attach_btn, LEFT)
    assert window.test_errors and "not connected" in window.test_errors[0]
