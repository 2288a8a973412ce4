"""Mission box: a short mission flown through the GUI on the mock, progress and pass/fail shown."""
from __future__ import annotations

import pytest
from PySide6 import QtCore

from tests.ui.conftest import connect
from tests.ui.pixels import grab

LEFT = QtCore.Qt.MouseButton.LeftButton

SHORT = """
[mission]
name = "gui_short"
mode = "onboard"

[[steps]]
type = "arm"

[[steps]]
type = "takeoff"
height = 0.4
duration = 1.5
criteria = { settle = { tol = 0.25, within = 2.0 } }

[[steps]]
type = "hover"
duration = 0.5
criteria = { max_error = 0.30 }

[[steps]]
type = "land"
duration = 1.0
"""


@pytest.mark.realtime  # GUI flight, real-time mock
@pytest.mark.parametrize("mode", ["onboard"])  # offboard: test_quick_goto_flight_offboard_...
def test_mission_runs_with_progress_and_report(qtbot, window, mock_cf, tmp_path, mode):
    win = window
    connect(qtbot, win, mock_cf.uri)
    fp = win.panels["FlightPanel"]
    box = fp.mission_box
    fp.mode.setCurrentIndex(fp.mode.findData(mode))
    win.show_dock("Flight")
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    box.path.setText(str(path))
    events = []
    box.progress_event.connect(events.append)
    qtbot.mouseClick(box.run_btn, LEFT)
    assert not box.run_btn.isEnabled()
    with qtbot.waitSignal(box.finished, timeout=25000) as blocker:
        pass
    report = blocker.args[0]
    assert any(e.kind == "start" for e in events) and any(e.kind == "done" for e in events)
    assert box.run_btn.isEnabled()
    assert box.result_lbl.text().startswith(("PASS", "FAIL"))
    assert report.status == "completed", (report.status, report.reason)
    assert report.mode == mode and (mode == "onboard" or report.loop["rate_hz"] > 90)
    assert box.report_view.topLevelItemCount() == len(report.steps) >= 3
    grab(fp, f"flight_panel_mission_{mode}")
    # the verdict shown is the report's (flight accuracy itself is tested by the mission suite)
    assert box.result_lbl.text().startswith("PASS" if report.passed else "FAIL")
    assert report.passed, [(s.title, [r.to_dict() for r in s.results]) for s in report.steps]
    assert box.bar.value() == 100


def test_bad_mission_file_refused_before_sending(qtbot, window, mock_cf, tmp_path):
    win = window
    connect(qtbot, win, mock_cf.uri)
    box = win.panels["FlightPanel"].mission_box
    bad = tmp_path / "bad.toml"
    bad.write_text('[mission]\nname = "x"\n[[steps]]\ntype = "takeoff"\nheight = -3\n')
    box.path.setText(str(bad))
    qtbot.mouseClick(box.run_btn, LEFT)
    assert box.result_lbl.text().startswith("refused")
    assert win.test_errors and win.test_errors[0].startswith("mission")
    assert box.run_btn.isEnabled()


@pytest.mark.realtime  # GUI flight, real-time mock
def test_emergency_stop_during_a_mission_aborts_it(qtbot, window, mock_cf, tmp_path):
    win = window
    connect(qtbot, win, mock_cf.uri)
    box = win.panels["FlightPanel"].mission_box
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    box.path.setText(str(path))
    qtbot.mouseClick(box.run_btn, LEFT)
    qtbot.waitUntil(lambda: (win.ctx.store.latest("stateEstimate.z") or 0.0) > 0.15, timeout=8000)
    qtbot.mouseClick(win.connect_bar.connect_btn, LEFT)  # disconnect refused while flying
    assert any("mission is running" in e for e in win.test_errors)
    with qtbot.waitSignal(box.finished, timeout=15000) as blocker:
        qtbot.keyClick(box.path, QtCore.Qt.Key.Key_Escape)
    report = blocker.args[0]
    # the runner ends an e-stopped mission as "aborted" or (timing) "cancelled": never a PASS
    assert report.status in ("aborted", "cancelled") and not report.passed
    assert box.result_lbl.text().startswith("FAIL")
    from cfindi.ui.session import supervisor_flags

    qtbot.waitUntil(lambda: supervisor_flags(win.ctx.store.latest("supervisor.info")).get("is_locked"),
                    timeout=3000)  # motors really stopped (latched)


@pytest.mark.realtime  # GUI flight, real-time mock
def test_quick_goto_flight_offboard_from_the_flight_panel(qtbot, window, mock_cf):
    win = window
    connect(qtbot, win, mock_cf.uri)
    fp = win.panels["FlightPanel"]
    fp.mode.setCurrentIndex(fp.mode.findData("offboard"))
    fp.height.setValue(0.5)
    fp.duration.setValue(1.5)
    fp.gx.setValue(0.3)
    fp.gy.setValue(0.0)
    fp.gz.setValue(0.5)
    fp.hold.setValue(1.0)
    m = fp.quick_flight_mission()
    assert m.mode == "offboard" and [s.type for s in m.steps] == ["arm", "takeoff", "goto", "hover", "land"]
    assert m.steps[2].args["pos_ned"] == pytest.approx((0.3, 0.0, -0.5))  # world z up -> NED down
    xs = []
    with qtbot.waitSignal(fp.mission_box.finished, timeout=25000) as blocker:
        qtbot.mouseClick(fp.quick_btn, LEFT)
        qtbot.waitUntil(lambda: xs.append(win.ctx.store.latest("stateEstimate.x") or 0.0)
                        or xs[-1] > 0.2, timeout=15000)
    report = blocker.args[0]
    assert report.status == "completed" and report.mode == "offboard", report.reason
    assert max(xs) > 0.2   # flew towards x = 0.3 m (firmware world frame)
