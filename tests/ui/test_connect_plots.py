"""Connect through the connect bar to the mock over real UDP; plots and vehicle view get data."""
from __future__ import annotations

import numpy as np
import pytest
from PySide6 import QtCore

from tests.ui.conftest import connect
from tests.ui.pixels import color_mask, grab, widget_rect_in
from cfindi.ui.widgets.scrolling_plot import COLORS


def test_connect_stream_plot_and_status(qtbot, window, mock_cf):
    win = window
    session = connect(qtbot, win, mock_cf.uri)
    store = win.ctx.store
    # default plots ask for position, attitude and gyro; the status stream gives battery etc.
    qtbot.waitUntil(lambda: len(store.window("gyro.x")[0]) > 50, timeout=30000)
    qtbot.waitUntil(lambda: store.latest("pm.vbat") is not None, timeout=30000)
    assert 3.0 < store.latest("pm.vbat") < 4.3
    t, z = store.window("stateEstimate.z")
    assert len(t) > 20 and np.all(np.diff(t) > 0) and abs(np.median(z)) < 0.05  # on the ground
    # the plot timer has copied the data into the first plot's curves
    plot = win.plots_panel.plots[0]
    qtbot.waitUntil(lambda: len(plot.shown_data("stateEstimate.x")[0]) > 20, timeout=30000)
    bar = win.connect_bar
    qtbot.waitUntil(lambda: "V" in bar.battery_lbl.text() and "latency" in bar.latency_lbl.text()
                    and "ms" in bar.latency_lbl.text(), timeout=30000)
    assert bar.state_lbl.text().startswith("connected")
    # any TOC variable can be added: motor.m1 is not plotted by default
    plot.add_channel("motor.m1")
    qtbot.waitUntil(lambda: "motor.m1" in session.subscribed and store.latest("motor.m1") is not None,
                    timeout=30000)
    gyro_plot = win.plots_panel.plots[2]
    qtbot.waitUntil(lambda: gyro_plot.redraws > 3, timeout=30000)

    def gyro_span() -> float:  # seconds of gyro.x the plot shows
        t = gyro_plot.shown_data("gyro.x")[0]
        return float(t[-1] - t[0]) if len(t) > 1 else 0.0

    # a curve across 40 % of the plot's width at least (the pixel count below grows with it)
    qtbot.waitUntil(lambda: gyro_span() >= 0.4 * gyro_plot.window_s, timeout=30000)
    x0, y0, x1, y1 = widget_rect_in(win, gyro_plot.plot)
    img = grab(win, "main_window_connected")[y0:y1, x0:x1].copy()
    img[:110, :200] = 255  # legend swatches
    assert color_mask(img, COLORS[0]).sum() > 100, "gyro.x curve not drawn in the plot"
    # vehicle view follows the state
    vp = win.panels["VehiclePanel"]
    qtbot.waitUntil(lambda: vp.position.position is not None, timeout=30000)
    assert "x " in vp.readout.text()
    assert not win.test_errors, win.test_errors


def test_unknown_variable_is_reported(qtbot, window, mock_cf):
    win = window
    connect(qtbot, win, mock_cf.uri)
    win.plots_panel.plots[0].add_channel("nope.notAVariable")
    qtbot.waitUntil(lambda: any("nope.notAVariable" in e for e in win.test_errors), timeout=30000)
    assert "nope.notAVariable" in win.console.plain_text()


def test_connect_timeout_is_shown(qtbot, window):
    win = window
    bar = win.connect_bar
    bar.uri.setCurrentText("udp://127.0.0.1:9")  # nothing listens there
    qtbot.mouseClick(bar.connect_btn, QtCore.Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: bool(win.test_errors), timeout=30000)
    assert win.ctx.session is None and bar.connect_btn.isEnabled()
    assert "connect" in win.test_errors[0]


@pytest.mark.realtime  # the embedded mock: a child process started and connected under the GUI's
# wall-clock limits (MockProcess start 10 s, Session.open 5 s); at load average ~19 the session
# was not there after 30 s (shake run 3, 2026-12-17), so it is judged with the realtime set
def test_scan_lists_the_mock_and_embedded_mock_button_connects(qtbot, window):
    from cfindi.mock.instance import MockCrazyflie

    win = window
    bar = win.connect_bar
    # a port of cflib's UDP scan range (19850-19859) that nobody else uses right now: bound by
    # the mock itself (was: probed free, then bound, a race with other workers' and users' mocks)
    m = _mock_in_scan_range(MockCrazyflie)
    port = m.port
    try:
        qtbot.mouseClick(bar.scan_btn, QtCore.Qt.MouseButton.LeftButton)
        qtbot.waitUntil(lambda: bar.scan_btn.isEnabled(), timeout=30000)
        found = [bar.uri.itemText(i) for i in range(bar.uri.count())]
        assert f"udp://127.0.0.1:{port}" in found
    finally:
        m.stop()
    # "Start embedded mock" with a fault and a disturbance: ephemeral port, then connect to it
    bar.mock_options.latency.setValue(2.0)
    bar.mock_options.added_mass.setValue(5.0)
    bar.mock_options.wind_x.setValue(0.5)
    qtbot.mouseClick(bar.mock_btn, QtCore.Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: win.ctx.session is not None or bool(win.test_errors), timeout=30000)
    assert win.ctx.session is not None, win.test_errors  # says why (start or connect error)
    assert win.ctx.mock is not None and win.ctx.session.uri == win.ctx.mock.uri
    qtbot.waitUntil(lambda: "mock disturbance at start" in win.console.plain_text(), timeout=30000)
    assert win.ctx.mock.running  # a child process (default)
    params = win.ctx.session.vehicle.params
    assert params.get("sim.addMass") == pytest.approx(0.005)
    assert params.get("sim.windX") == pytest.approx(0.5)
    vehicle = win.ctx.session.vehicle
    qtbot.waitUntil(lambda: vehicle.stats().latency_p95_ms > 0, timeout=30000)
    assert vehicle.stats().latency_p95_ms >= 2.0  # the mock delays every reply by 2 ms
    qtbot.waitUntil(lambda: win.ctx.store.latest("pm.vbat") is not None, timeout=30000)
    proc = win.ctx.mock
    qtbot.mouseClick(bar.mock_btn, QtCore.Qt.MouseButton.LeftButton)  # stop: disconnects first
    assert win.ctx.mock is None and win.ctx.session is None
    qtbot.waitUntil(lambda: not proc.running, timeout=30000)
    assert not win.test_errors, win.test_errors


def _mock_in_scan_range(factory):
    """A mock bound to the highest free port of cflib's UDP scan range (19850-19859)."""
    from cfindi.errors import LinkError

    for port in range(19859, 19849, -1):
        try:
            return factory(port=port)
        except LinkError:  # taken (another worker's or user's mock): the next one
            continue
    pytest.fail("every port of cflib's UDP scan range 19850-19859 is taken")


@pytest.mark.realtime  # link-loss detection on wall time, GUI
def test_link_loss_is_shown_and_reconnect_resumes_telemetry(qtbot, window, mock_cf):
    win = window
    connect(qtbot, win, mock_cf.uri)
    store = win.ctx.store
    qtbot.waitUntil(lambda: store.latest("pm.vbat") is not None, timeout=3000)
    mock_cf.go_silent(1.5)
    qtbot.waitUntil(lambda: any("link lost" in e for e in win.test_errors), timeout=3000)
    bar = win.connect_bar
    assert bar.state_lbl.text().startswith("lost") and bar.connect_btn.text() == "Reconnect"
    n_before = store.version("pm.vbat")
    qtbot.mouseClick(bar.connect_btn, QtCore.Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: bar.connect_btn.text() == "Disconnect", timeout=9000)
    qtbot.waitUntil(lambda: store.version("pm.vbat") > n_before + 5, timeout=4000)
    assert win.ctx.session.vehicle.connected


def test_parameters_tab_edits_any_parameter_and_lists_log_blocks(qtbot, window, mock_cf):
    win = window
    session = connect(qtbot, win, mock_cf.uri)
    pp = win.panels["ParamsPanel"]
    win.show_dock("Parameters, log blocks")
    pp.refresh()
    assert "supervisor.landedTimeout" in pp._items and pp.blocks.topLevelItemCount() >= 1
    assert "link budget OK" in pp.budget.text()
    pp.set_value("supervisor.landedTimeout", "2500")
    qtbot.waitUntil(lambda: pp._items["supervisor.landedTimeout"].text(3) == "2500", timeout=30000)
    assert mock_cf.server.call(lambda: mock_cf.core.params.get("supervisor.landedTimeout")) == 2500
    pp.set_value("supervisor.landedTimeout", "abc")
    assert any("not a number" in e for e in win.test_errors)
    pp.filter.setText("landedtimeout")
    assert not pp._items["supervisor.landedTimeout"].isHidden()
    assert pp._items["ctrlINDI.g1_p"].isHidden()
    assert session.vehicle.connected


def test_closing_while_connecting_leaves_no_link_running(qtbot, window, mock_cf):
    import threading

    win = window
    bar = win.connect_bar
    bar.uri.setCurrentText(mock_cf.uri)
    qtbot.mouseClick(bar.connect_btn, QtCore.Qt.MouseButton.LeftButton)
    win.close()  # the connect task is still running
    assert win.ctx.session is None
    qtbot.waitUntil(lambda: not any(t.name == "cfindi-link-monitor" and t.is_alive()
                                    for t in threading.enumerate()), timeout=30000)


def test_adding_variables_quickly_subscribes_each_once_without_errors(qtbot, window, mock_cf):
    win = window
    session = connect(qtbot, win, mock_cf.uri)
    plot = win.plots_panel.plots[0]
    # the second add re-announces the first while its subscribe task still runs
    plot.add_channel("motor.m1")
    plot.add_channel("motor.m2")
    plot.add_channel("motor.m3")
    qtbot.waitUntil(lambda: all(n in session.subscribed for n in ("motor.m1", "motor.m2", "motor.m3")),
                    timeout=30000)
    qtbot.waitUntil(lambda: store_has(win, "motor.m3"), timeout=30000)
    qtbot.waitUntil(lambda: not win._subs_pending, timeout=30000)  # task results reach the UI
    assert not win.test_errors, win.test_errors


def store_has(win, name: str) -> bool:
    return win.ctx.store.latest(name) is not None
