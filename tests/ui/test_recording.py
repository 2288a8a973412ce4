"""Log recording panel: a recording of the mock's telemetry is a readable cfindi flight log."""
from __future__ import annotations

import numpy as np
import pytest
from PySide6 import QtCore

from cfindi.logs import read_log
from tests.ui.conftest import connect

LEFT = QtCore.Qt.MouseButton.LeftButton


def test_record_with_event_and_read_back(qtbot, window, mock_cf, tmp_path):
    win = window
    connect(qtbot, win, mock_cf.uri)
    rp = win.panels["RecordingPanel"]
    rp.dir.setText(str(tmp_path))
    qtbot.mouseClick(rp.start_btn, LEFT)
    qtbot.waitUntil(lambda: rp.recorder is not None and rp.recorder.rows > 50, timeout=30000)
    dp = win.panels["DisturbancePanel"]
    dp.mass.setValue(5.0)
    qtbot.mouseClick(dp.attach_btn, LEFT)
    qtbot.waitUntil(lambda: "sim.addMass = 0.005" in win.console.plain_text(), timeout=30000)
    rec = rp.recorder
    qtbot.waitUntil(lambda: rec.rows > 150, timeout=30000)
    qtbot.mouseClick(rp.stop_btn, LEFT)
    qtbot.waitUntil(lambda: rp.last_path is not None, timeout=30000)
    log = read_log(rp.last_path)
    assert not log.truncated
    for name in ("gyro.x", "acc.z", "stateEstimate.z", "ctrlINDI.cmd_thrust"):
        assert name in log.columns, name
    assert len(log) >= 150 and np.all(np.diff(log.time) > 0)
    assert log.rate_hz == pytest.approx(100.0)
    assert abs(np.nanmedian(np.diff(log.time)) - 0.01) < 0.002   # 100 Hz, Crazyflie time
    ev = [e for e in log.events() if e["kind"] == "mass_attach"]
    assert ev and ev[0]["mass_kg"] == pytest.approx(0.005) and log.time[0] <= ev[0]["t"] <= log.time[-1] + 0.5
    assert log.meta.vehicle["mass"] == pytest.approx(0.029)
    assert log.meta.params["ctrlINDI.g1_p"] == pytest.approx(0.0066146, rel=1e-5)
    assert not win.test_errors, win.test_errors
