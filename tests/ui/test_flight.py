"""Take off, step, land and emergency-stop through the GUI's buttons against the mock (real UDP)."""
from __future__ import annotations

import pytest

from PySide6 import QtCore

from cfindi.logs import read_log
from tests.ui.conftest import connect, wait_for
from tests.ui.pixels import color_mask, grab
from cfindi.ui.session import supervisor_flags

LEFT = QtCore.Qt.MouseButton.LeftButton


def _z(win):
    return win.ctx.store.latest("stateEstimate.z") or 0.0


@pytest.mark.realtime  # GUI flight, real-time mock
def test_takeoff_step_land_then_estop(qtbot, window, mock_cf, tmp_path):
    win = window
    session = connect(qtbot, win, mock_cf.uri)
    win.plots_panel.plots[0].add_channel("motor.m1")
    qtbot.waitUntil(lambda: "motor.m1" in session.subscribed, timeout=4000)
    fp = win.panels["FlightPanel"]
    win.show_dock("Flight")
    qtbot.mouseClick(fp.arm_btn, LEFT)
    qtbot.waitUntil(lambda: fp.status.text() == "arm: sent", timeout=3000)
    fp.height.setValue(0.5)
    fp.duration.setValue(1.0)
    qtbot.mouseClick(fp.takeoff_btn, LEFT)
    wait_for(qtbot, win, lambda: _z(win) > 0.4, 8000, "take-off to 0.4 m")
    qtbot.waitUntil(lambda: supervisor_flags(win.ctx.store.latest("supervisor.info")).get("is_flying"),
                    timeout=3000)
    # +x position step of 0.3 m from the take-off setpoint
    fp.step.setValue(0.3)
    x0 = win.ctx.store.latest("stateEstimate.x")
    qtbot.mouseClick(fp.step_btns["+x"], LEFT)
    qtbot.waitUntil(lambda: win.ctx.store.latest("stateEstimate.x") > x0 + 0.25, timeout=6000)
    assert win.ctx.extras["setpoint_fw"][0] == x0 + 0.3 or abs(win.ctx.extras["setpoint_fw"][0] - 0.3) < 0.05
    vp = win.panels["VehiclePanel"]
    win.show_dock("Vehicle")
    img = grab(vp, "vehicle_view_flying")
    assert color_mask(img, "#56B4E9").sum() > 20, "trail not drawn"
    assert color_mask(img, "#D55E00").sum() > 5, "setpoint not drawn"
    qtbot.mouseClick(fp.land_btn, LEFT)
    qtbot.waitUntil(lambda: _z(win) < 0.05, timeout=6000)
    # the flight's log: written to $CFINDI_OUT/flights, complete, the climb and the step in it
    qtbot.waitUntil(lambda: fp.flight is None and fp.last_flight is not None, timeout=8000)
    first = fp.last_flight.log_path
    assert first.parent == tmp_path / "out" / "flights" and first.name.startswith("flight-onboard")
    log = read_log(first)
    assert not log.truncated and log["stateEstimate.z"].max() > 0.4
    assert log["stateEstimate.x"].max() > x0 + 0.25
    assert "landed" in [e["state"] for e in log.meta.events if e["kind"] == "state"]
    # fly again and stop with the Esc key: motors off, supervisor locked, vehicle falls
    qtbot.mouseClick(fp.takeoff_btn, LEFT)
    wait_for(qtbot, win, lambda: _z(win) > 0.3, 6000, "second take-off to 0.3 m")
    qtbot.keyClick(win.plots_panel.window, QtCore.Qt.Key.Key_Escape)  # focus anywhere: app shortcut
    assert win.connect_bar.estop_count == 1
    qtbot.waitUntil(lambda: supervisor_flags(win.ctx.store.latest("supervisor.info")).get("is_locked"),
                    timeout=3000)
    assert max(win.ctx.store.window("motor.m1", seconds=1.0)[1]) > 10000  # motors were running
    qtbot.waitUntil(lambda: _z(win) < 0.05, timeout=4000)
    t_stop = win.ctx.store.t_last
    qtbot.waitUntil(lambda: win.ctx.store.t_last > t_stop + 0.3, timeout=2000)
    assert max(win.ctx.store.window("motor.m1", seconds=0.3)[1]) == 0.0
    qtbot.waitUntil(lambda: fp.flight is None and fp.last_flight.log_path != first, timeout=8000)
    stopped = read_log(fp.last_flight.log_path)  # the e-stopped flight has its own log
    states = [e["state"] for e in stopped.meta.events if e["kind"] == "state"]
    assert not stopped.truncated and states[-2:] == ["estop", "closed"], states
    assert "EMERGENCY STOP" in win.console.plain_text()
    assert "SUP: " in win.console.plain_text()  # the vehicle's console text (supervisor lines)
    assert not win.test_errors, win.test_errors


def test_commands_without_connection_are_refused_with_message(qtbot, window):
    win = window
    fp = win.panels["FlightPanel"]
    qtbot.mouseClick(fp.takeoff_btn, LEFT)
    qtbot.mouseClick(win.connect_bar.estop_btn, LEFT)
    assert any("not connected" in e for e in win.test_errors)
    assert len(win.test_errors) == 2
