"""Offboard INDI from the GUI: per-gain offboard editing in the INDI panel (refusals shown, the
applied set used by the next flight), and an offboard take-off -> hover -> land through the
flight panel's buttons on the mock (real UDP) with the host outer loop doing the flying."""
from __future__ import annotations

import pytest

import numpy as np
from PySide6 import QtCore

from cfindi.control.gains import ThesisGains
from cfindi.fw import link_names as N
from cfindi.offboard.safety import SafetyConfig
from tests.ui.conftest import connect, wait_for
from tests.ui.pixels import grab

#: GUI flights against the real-time mock (Qt event loop on wall time)
pytestmark = pytest.mark.realtime

LEFT = QtCore.Qt.MouseButton.LeftButton


def test_offboard_gain_editor_refuses_bad_values_and_applies_good_ones(qtbot, window):
    win = window
    ed = win.panels["IndiPanel"].offboard
    assert win.ctx.extras["offboard_gains"] == "firmware_like"  # the default set, as `cfindi fly`
    for key, text in (("k_xi.n", "nan"), ("k_v.e", "20"), ("max_tilt", "abc")):
        ed.set_new_value(key, text)
        qtbot.mouseClick(ed.apply_btn, LEFT)
        assert ed.status_of(key) == "refused", (key, ed.status_of(key))
        assert win.ctx.extras["offboard_gains"] == "firmware_like"  # nothing applied
        assert ed.in_force.text().startswith("REFUSED")
        ed.set_new_value(key, "")
    assert len(win.test_errors) == 3 and all(e.startswith("offboard gains") for e in win.test_errors)
    ed.set_new_value("k_xi.n", "1.2")
    ed.set_new_value("max_tilt", "12")
    qtbot.mouseClick(ed.apply_btn, LEFT)
    g = win.ctx.extras["offboard_gains"]
    assert isinstance(g, ThesisGains) and g.k_xi == (1.2, 1.0, 1.0)
    assert g.max_tilt == np.radians(12.0)
    assert ed.status_of("k_xi.n") == "applied" and "edited: k_xi.n, max_tilt" in ed.in_force.text()
    ip = win.panels["IndiPanel"]
    win.show_dock("INDI parameters")
    ip.tabs.setCurrentWidget(ed)
    grab(ip, "indi_panel_offboard_gains")
    ed.gain_set.setCurrentText("thesis")  # another set: edits cleared, the set itself applies
    assert win.ctx.extras["offboard_gains"] == "thesis" and not ed.edits()


def test_offboard_takeoff_and_land_through_the_buttons(qtbot, window, mock_cf):
    win = window
    session = connect(qtbot, win, mock_cf.uri)
    for name in ("motor.m1", *N.SIM_POS):  # sim.*: the mock's true position, over the link
        win.plots_panel.plots[0].add_channel(name)
    qtbot.waitUntil(lambda: {"motor.m1", *N.SIM_POS} <= set(session.subscribed), timeout=4000)
    ed = win.panels["IndiPanel"].offboard
    ed.set_new_value("k_xi.n", "1.2")
    ed.set_new_value("k_xi.e", "1.2")
    qtbot.mouseClick(ed.apply_btn, LEFT)
    fp = win.panels["FlightPanel"]
    win.show_dock("Flight")
    fp.safety = SafetyConfig(stale_s=0.45)  # in-process mock + GUI + another worker, 2 cores
    fp.mode.setCurrentIndex(fp.mode.findData("offboard"))
    fp.height.setValue(0.5)
    fp.duration.setValue(1.5)
    z0 = mock_cf.read(lambda v: float(v.x[0, 2]))  # true NED z on the ground
    qtbot.mouseClick(fp.goto_btn, LEFT)  # before a take-off: refused, nothing created
    assert fp.flight is None and any("take off first" in e for e in win.test_errors)
    win.test_errors.clear()
    qtbot.mouseClick(fp.takeoff_btn, LEFT)
    fs = fp.flight
    assert fs is not None and fs.mode == "offboard"
    assert not fp.mode.isEnabled() and not fp.mission_box.run_btn.isEnabled()  # locked in flight
    wait_for(qtbot, win, lambda: fs.state == "flying", 15000, "offboard take-off")
    assert fs.controller.outer.gains.k_xi == (1.2, 1.2, 1.0)  # the editor's gains are flown
    assert "edited: k_xi.n, k_xi.e" in fp.gains_used.text()
    # hover: the mock's true position (sim.* telemetry, ENU) over 1.5 s after 1 s of settling
    # (store time axis) — every 100 Hz sample, however often this (busy) UI thread gets to poll
    target = np.array([0.0, 0.0, -z0 + 0.5])
    store = win.ctx.store
    t_start = store.t_last + 1.0
    qtbot.waitUntil(lambda: store.t_last >= t_start + 1.5, timeout=8000)
    t, x = store.window("sim.x", seconds=1.5, t_end=t_start + 1.5)
    truth = np.column_stack([x] + [np.interp(t, *store.window(n, seconds=1.6, t_end=t_start + 1.5))
                                   for n in N.SIM_POS[1:]])
    errs = np.linalg.norm(truth - target, axis=1)
    print(f"GUI offboard hover, true error over 1.5 s: max {errs.max():.4f} m ({len(errs)} samples)")
    assert len(errs) > 100 and errs.max() < 0.05, (len(errs), errs.max())
    assert mock_cf.read(lambda v: v.active_setpoint.source) == "rpyt"  # attitude, not HL/position
    steps_hover = fs.controller.metrics().steps
    assert steps_hover > 200  # the host outer loop ran at every telemetry sample
    grab(fp, "flight_panel_offboard_hover")
    # every session event the panel shows (its status line keeps only the newest: a later event
    # may replace the hold's before a poll sees it)
    shown = []
    fp.session_event.connect(lambda ev: shown.append((ev.kind, f"{ev.state}: {ev.text}")))
    qtbot.mouseClick(fp.hold_btn, LEFT)  # hold where the reference is
    qtbot.waitUntil(lambda: any(t.startswith("flying: hold: holding") for _, t in shown),
                    timeout=3000)
    assert fs.state == "flying" and not [k for k, _ in shown if k in ("failsafe", "error")]
    with qtbot.waitSignal(fp.flight_finished, timeout=15000) as blocker:
        qtbot.mouseClick(fp.land_btn, LEFT)
    assert blocker.args[0] is fs and fs.state == "closed" and fp.flight is None
    met = fs.controller.metrics()
    print(f"GUI offboard flight: host loop {met.steps} steps at {met.rate_hz:.1f} Hz")
    # the host loop kept running, above its late-scheduling failsafe (30 Hz for 1 s) with
    # margin. Its 100 Hz figure is the bench's job (cfindi bench gui/offboard): here the GUI,
    # the in-process mock and the loop share one interpreter beside two other realtime
    # workers, where fresh-clone CI runs measured 65-67 Hz over the whole flight while the
    # hover error above stayed within 5 cm
    assert met.steps > steps_hover and met.rate_hz > 45
    assert mock_cf.read(lambda v: float(v.x[0, 2])) > z0 - 0.05  # on the ground
    t_land = win.ctx.store.t_last
    qtbot.waitUntil(lambda: win.ctx.store.t_last > t_land + 0.3, timeout=3000)
    assert max(win.ctx.store.window("motor.m1", seconds=0.3)[1]) == 0.0  # motors off
    assert fp.mode.isEnabled() and fp.mission_box.run_btn.isEnabled() and session.mission is None
    assert "last flight (offboard, closed)" in fp.gains_used.text()
    assert "host loop" in fp.gains_used.text()
    assert not win.test_errors, win.test_errors


def test_closing_the_window_mid_flight_lands_first(qtbot, window, mock_cf):
    win = window
    connect(qtbot, win, mock_cf.uri)
    fp = win.panels["FlightPanel"]
    fp.safety = SafetyConfig(stale_s=0.45)
    fp.mode.setCurrentIndex(fp.mode.findData("offboard"))
    fp.height.setValue(0.4)
    fp.duration.setValue(1.0)
    z0 = mock_cf.read(lambda v: float(v.x[0, 2]))
    qtbot.mouseClick(fp.takeoff_btn, LEFT)
    fs = fp.flight
    wait_for(qtbot, win, lambda: fs.state == "flying", 15000, "offboard take-off")
    qtbot.mouseClick(win.connect_bar.connect_btn, LEFT)  # disconnect refused while flying
    assert any("mission is running" in e for e in win.test_errors)
    win.close()  # lands (cancel), closes the flight session, then the link
    assert fs.state == "closed" and fs.controller.safety.mode.value == "nominal"
    assert mock_cf.read(lambda v: float(v.x[0, 2])) > z0 - 0.05  # on the ground
    assert mock_cf.read(lambda v: list(v.pwm)) == [0, 0, 0, 0]  # motors off
