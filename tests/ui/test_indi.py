"""INDI panel: read, edit, validate, upload with read-back against the mock; bad values refused."""
from __future__ import annotations

import pytest
from PySide6 import QtCore

from tests.ui.conftest import connect
from tests.ui.pixels import grab

LEFT = QtCore.Qt.MouseButton.LeftButton


def _onboard(mock_cf, name):
    return mock_cf.server.call(lambda: mock_cf.core.params.get(name))


def test_edit_upload_readback_and_file_roundtrip(qtbot, window, mock_cf, tmp_path):
    win = window
    connect(qtbot, win, mock_cf.uri)
    ip = win.panels["IndiPanel"]
    win.show_dock("INDI parameters")
    qtbot.mouseClick(ip.read_btn, LEFT)
    qtbot.waitUntil(lambda: ip.vehicle_value("ctrlINDI.g1_p") != "", timeout=30000)
    assert float(ip.vehicle_value("ctrlINDI.g1_p")) == pytest.approx(0.0066146, rel=1e-5)
    ip.set_new_value("ctrlINDI.g1_p", 0.0071)
    ip.set_new_value("posCtrlIndi.K_xi_z", 1.2)
    qtbot.mouseClick(ip.upload_btn, LEFT)
    qtbot.waitUntil(lambda: ip.status_of("ctrlINDI.g1_p").startswith("read back")
                    or bool(win.test_errors), timeout=30000)
    assert not win.test_errors, (win.test_errors, win.console.plain_text()[-1500:])
    assert float(ip.vehicle_value("ctrlINDI.g1_p")) == pytest.approx(0.0071, rel=1e-6)
    assert _onboard(mock_cf, "ctrlINDI.g1_p") == pytest.approx(0.0071, rel=1e-6)
    assert _onboard(mock_cf, "posCtrlIndi.K_xi_z") == pytest.approx(1.2, rel=1e-6)
    assert _onboard(mock_cf, "stabilizer.controller") == 3  # written last by the upload
    names = [w[0] for w in ip.last_report.written]
    assert names[-1] == "stabilizer.controller" and names[0] == "ctrlINDI.g1_p"
    grab(win, "indi_panel_uploaded")
    # persist: the firmware INDI parameters are volatile -> reported, not silently "stored"
    ip.persist.setChecked(True)
    ip.set_new_value("posCtrlIndi.K_xi_z", 1.3)
    qtbot.mouseClick(ip.upload_btn, LEFT)
    qtbot.waitUntil(lambda: "not persistent" in ip.message.toPlainText(), timeout=30000)
    assert ip.last_report.not_persistent and not ip.last_report.persisted
    ip.persist.setChecked(False)
    # save -> load round trip through a parameter file
    path = tmp_path / "indi.toml"
    ip.save_file(str(path))
    ip.set_new_value("ctrlINDI.g1_p", "")
    ip.load_file(str(path))
    assert float(ip.edited_values()["ctrlINDI.g1_p"]) == pytest.approx(0.0071)
    assert not win.test_errors, win.test_errors


def test_unsafe_values_are_refused_and_nothing_sent(qtbot, window, mock_cf):
    win = window
    connect(qtbot, win, mock_cf.uri)
    ip = win.panels["IndiPanel"]
    for k, bad in enumerate(["-0.5", "nan", "abc"]):
        ip.set_new_value("ctrlINDI.g1_q", bad)
        qtbot.mouseClick(ip.upload_btn, LEFT)
        assert len(win.test_errors) == k + 1 and "INDI validate" in win.test_errors[k], bad
        assert ip.status_of("ctrlINDI.g1_q") == "refused", bad
        assert "nothing sent" in ip.message.toPlainText()
    assert _onboard(mock_cf, "ctrlINDI.g1_q") == pytest.approx(0.0052125, rel=1e-5)
