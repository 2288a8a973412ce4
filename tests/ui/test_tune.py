"""Tune panel end to end against the real mock (heavy preset) over cflib: start, the diff is
shown and confirmed with the button, the before/after table and the verdict appear."""
from __future__ import annotations

from pathlib import Path

import pytest
from PySide6 import QtCore

from tests.ui.conftest import connect

LEFT = QtCore.Qt.MouseButton.LeftButton
#: the ~9 s validation mission of the tune tests (the panel's stages, not the criteria)
SHORT_VALIDATION = Path(__file__).parents[1] / "tune" / "data" / "tune_validation_short.toml"


@pytest.fixture
def heavy_mock():
    from cfindi.mock.instance import MockCrazyflie

    m = MockCrazyflie(port=0, speed="realtime", controller=3, seed=4, vehicle="heavy")
    try:
        yield m
    finally:
        m.stop()


@pytest.mark.realtime  # GUI tune against the real-time mock
@pytest.mark.slow  # a whole tune in real time (~70 s)
def test_tune_panel_end_to_end(qtbot, heavy_mock, window, tmp_path):
    win = window
    connect(qtbot, win, heavy_mock.uri)
    tp = win.panels["TunePanel"]
    win.show_dock("Tune")
    # stale_s 1.0: the panel's stages are tested here, not the stale-telemetry failsafe (tested
    # at 0.45 s elsewhere); a whole tune in real time beside other realtime workers saw
    # 476 ms telemetry gaps in a fresh-clone CI run
    tp.start(out=tmp_path / "tune", safety={"stale_s": 1.0}, reexcite=0,
             validate_runs=1, ident_flights=1,  # the panel, not the rules (tests/tune)
             validation=SHORT_VALIDATION)
    qtbot.waitUntil(lambda: tp.confirm_btn.isEnabled() or tp.report is not None, timeout=150000)
    assert tp.report is None, tp.verdict_lbl.text()
    assert tp.diff.rowCount() == 7          # tau, act_dyn_tau, g1_p/q/r, g2, K_cmd
    names = [tp.diff.item(i, 0).text() for i in range(7)]
    assert "ctrlINDI.g1_p" in names and "tau" in names and "act_dyn_tau" in names
    assert tp.progress.value() == 4          # preflight .. estimate done
    qtbot.mouseClick(tp.confirm_btn, LEFT)
    qtbot.waitUntil(lambda: tp.report is not None, timeout=120000)
    rep = tp.report
    assert rep.status == "completed", rep.reason
    assert rep.stages["apply"]["data"]["uploaded"]
    assert tp.table.rowCount() == len(rep.comparison) >= 3
    assert rep.verdict in tp.verdict_lbl.text()
    assert tp.progress.value() == 7
    assert (tmp_path / "tune" / "tune_report.md").exists()
    assert not win.test_errors, win.test_errors


def test_tune_without_connection_is_refused(qtbot, window):
    tp = window.panels["TunePanel"]
    qtbot.mouseClick(tp.start_btn, LEFT)
    assert window.test_errors and "not connected" in window.test_errors[0]
