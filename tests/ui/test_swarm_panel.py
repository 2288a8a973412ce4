"""Swarm panel against three real-time mocks in one shared world (real cflib over UDP, real Qt
widgets offscreen): the top view shows every vehicle moving with its trail; *Land selected*
lands one while the others fly on; *Land all* lands all; *EMERGENCY STOP ALL* stops every
motor (seen in each vehicle's recorded telemetry)."""
from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage
from PySide6 import QtCore

from cfindi import frames
from cfindi.fw import link_names as N
from cfindi.logs import read_log
from cfindi.swarm import swarm_from_dict
from cfindi.ui.widgets.swarm_view import PHASE_COLOURS, TRAIL_COLOURS
from tests.ui.conftest import wait_for
from tests.ui.pixels import color_mask, grab

logging.getLogger("cflib").setLevel(logging.CRITICAL)
pytestmark = pytest.mark.realtime  # SwarmRunner paces its monitor on wall time
LEFT = QtCore.Qt.MouseButton.LeftButton
NAMES = ("a", "b", "c")
ROOT = Path(__file__).resolve().parents[2]
#: this process hosts Qt and three flight loops on a shared 2-core VM: whole-process pauses of
#: ~0.45 s were seen under load (all three vehicles "stale" at once); the panel is tested here,
#: the stale-data failsafe in tests/offboard and tests/swarm
STALE_S = 1.0


def _swarm(**head):
    vehicles = [{"name": n, "uri": f"udp://x:{i + 1}", "start_ned": [0.0, 0.8 * (i - 1), 0.0],
                 "mode": "offboard" if n == "b" else "onboard"} for i, n in enumerate(NAMES)]
    steps = [{"type": "arm"}, {"type": "takeoff", "height": 0.4, "duration": 1.0, "hold": 0.5},
             {"type": "goto", "pos_ned": [0.6, 0.0, -0.4], "duration": 8.0, "ramp": 1.0},
             {"type": "land", "duration": 1.0}]
    return swarm_from_dict({"mission": {
        "name": "gui3", "mode": "onboard", "gains": "firmware_like", "min_separation": 0.3,
        "safety": {"stale_s": STALE_S}, "log": list(N.MOTOR), **head},
        "vehicles": vehicles, "steps": steps})


def _mock_process(starts_enu, seed: int = 1):
    """``python -m cfindi.mock --count N`` in a child process (the three 1 kHz mock loops do
    not compete with the GUI and the three flight loops for this interpreter's GIL), on
    ephemeral ports: (process, URIs in vehicle order)."""
    args = [sys.executable, "-m", "cfindi.mock", "--port", "0", "--count", str(len(starts_enu)),
            "--seed", str(seed)] + [f"--start={x:g},{y:g},{z:g}" for x, y, z in starts_enu]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)}, cwd=ROOT)
    uris: list[str] = []
    done = threading.Event()

    def read() -> None:  # a pipe is read by a thread: the deadline below stays in charge
        for line in proc.stdout:
            if line.startswith("udp://"):
                uris.append(line.strip())
                if len(uris) == len(starts_enu):
                    done.set()
        done.set()

    threading.Thread(target=read, daemon=True).start()
    if not done.wait(120.0) or len(uris) < len(starts_enu):  # numba kernels load first
        proc.kill()
        raise AssertionError(f"mock process gave {uris} only (exit {proc.poll()})")
    return proc, uris


@pytest.fixture
def three(window, request):
    """(window, swarm panel, swarm mission, URIs): 3 mocks at the file's starts, one world
    (``@pytest.mark.parametrize("three", [{...}], indirect=True)``: mission head keys)."""
    sm = _swarm(**getattr(request, "param", {}))
    proc, uris = _mock_process([tuple(float(c) for c in frames.ned_to_enu(v.start_ned))
                                for v in sm.vehicles])
    window.show_dock("Swarm")  # in front, as a user would have it
    try:
        yield window, window.panels["SwarmPanel"], sm, uris
    finally:
        p = window.panels["SwarmPanel"]
        if p.runner is not None and window.ctx.tasks.running("swarm"):
            p.runner.emergency_stop()
            window.ctx.tasks.wait(30000)
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(20.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5.0)


def _fly_until_all_move(qtbot, win, panel, sm, uris):
    assert panel.run_swarm(sm, uris=uris)
    wait_for(qtbot, win, lambda: panel.report is not None or all(
        s.phase == "flying" and s.pos_ned is not None and s.pos_ned[2] < -0.25
        for s in panel.board.snapshot()), 30000, "all three airborne")
    assert panel.report is None, panel.report.lines()  # ended before all three flew
    wait_for(qtbot, win, lambda: all(panel.view.trail_length(n) > 0.25 for n in NAMES),
             15000, "all three trails growing")
    view = panel.view
    assert set(view.tracks) == set(NAMES)
    xy = np.array([view.tracks[n].xy for n in NAMES])
    # shown where they are: the view's x, y are the estimates in the firmware world frame
    for n, p in zip(NAMES, xy):
        est = next(s.pos_ned for s in panel.board.snapshot() if s.name == n)
        assert np.allclose(p, frames.ned_to_enu(est)[:2], atol=0.15)
    assert np.min(np.diff(np.sort(xy[:, 1]))) > 0.5  # three separate vehicles, 0.8 m apart
    rows = {panel.table.item(i, 0).text(): panel.table.item(i, 1).text() for i in range(3)}
    assert rows == dict.fromkeys(NAMES, "flying")
    # on screen: three separate markers in the "flying" colour, and each vehicle's trail
    rgb = grab(panel.view, "swarm_top_view_flying")
    marker = color_mask(rgb, PHASE_COLOURS["flying"], tol=30)
    blobs, _ = ndimage.label(ndimage.binary_dilation(marker, iterations=3))  # a trail across
    sizes = np.bincount(blobs[marker])[1:]  # a marker splits it: the pieces join again
    assert np.sum(sizes >= 60) == 3, sorted(sizes.tolist())
    for k in range(3):
        assert np.sum(color_mask(rgb, TRAIL_COLOURS[k], tol=30)) >= 10, ("trail", NAMES[k])


def _recorded(rep):
    """(motor commands, true altitude [m]) of a vehicle's flight log, row by row (the mock's
    ``motor.m*`` and ``sim.z`` as cflib received them)."""
    log = read_log(rep.log)
    motors = np.column_stack([log.series(n)[1] for n in N.MOTOR])
    return motors, log.series(N.SIM_POS[2])[1]


def _after(uris: list[str]) -> list[tuple[list[float], float]]:
    """Connect again after the swarm closed its links (real cflib): each vehicle's motor
    commands and true altitude [m] (``motor.m*``, ``sim.z`` telemetry) as the mock reports
    them now."""
    from cfindi.link import Vehicle

    out = []
    for uri in uris:
        v = Vehicle(uri, cache_dir=False).connect(15.0)
        try:
            st = v.telemetry.subscribe(list(N.MOTOR) + [N.SIM_POS[2]], 20.0)
            s = st.wait_next(0, 5.0)
            assert s is not None, uri
            out.append(([float(s.values[n]) for n in N.MOTOR], float(s.values[N.SIM_POS[2]])))
        finally:
            v.close()
    return out


def _true_altitude(panel, name: str) -> float:
    """The newest recorded true altitude [m] of ``name`` (the mock's ``sim.z`` telemetry)."""
    m = next(m for m in panel.runner.members if m.name == name)
    s = m.flight.ctrl.stream.latest()  # the flight loop's stream carries sim.* on a mock
    return float(s.values.get(N.SIM_POS[2], float("nan"))) if s is not None else float("nan")


def test_land_selected_then_land_all(qtbot, three):
    win, panel, sm, uris = three
    _fly_until_all_move(qtbot, win, panel, sm, uris)
    panel.select(["c"])
    qtbot.mouseClick(panel.land_one_btn, LEFT)
    wait_for(qtbot, win, lambda: _true_altitude(panel, "c") < 0.05, 15000, "c landed")
    phases = {s.name: s.phase for s in panel.board.snapshot()}
    assert phases["a"] == phases["b"] == "flying" and phases["c"] in ("landing", "cancelled")
    assert _true_altitude(panel, "a") > 0.25 and _true_altitude(panel, "b") > 0.25  # fly on
    qtbot.mouseClick(panel.land_all_btn, LEFT)
    with qtbot.waitSignal(panel.finished, timeout=30000) as sig:
        pass
    rep = sig.args[0]
    assert rep.status == "cancelled", rep.lines()
    for name in NAMES:
        r = rep.vehicles[name]
        assert r.status == "cancelled" and not r.failsafe_events, r.lines()
        motors, z = _recorded(r)
        assert np.nanmax(z) > 0.3 and np.max(motors) > 10000, name  # it flew
    assert panel.run_btn.isEnabled() and "cancelled" in panel.result_lbl.text()
    for name, (motors, z) in zip(NAMES, _after(uris)):  # landed: on the ground, motors off
        assert motors == [0.0] * 4 and z < 0.05, (name, motors, z)


def test_emergency_stop_all_stops_every_motor(qtbot, three):
    win, panel, sm, uris = three
    _fly_until_all_move(qtbot, win, panel, sm, uris)
    qtbot.mouseClick(panel.estop_all_btn, LEFT)
    with qtbot.waitSignal(panel.finished, timeout=30000) as sig:
        pass
    rep = sig.args[0]
    assert rep.status == "aborted", rep.lines()
    for name in NAMES:
        r = rep.vehicles[name]
        assert [e[1] for e in r.failsafe_events][-1:] == ["estop"], r.failsafe_events
        motors, _ = _recorded(r)
        assert np.max(motors) > 10000, name  # they were flying
    assert [panel.table.item(i, 2).text() for i in range(3)] == ["estop"] * 3
    for name, (motors, z) in zip(NAMES, _after(uris)):  # latched: motors off, fallen
        assert motors == [0.0] * 4 and z < 0.05, (name, motors, z)


@pytest.mark.parametrize("three", [{"hold_s": 1.0}], indirect=True)
def test_emergency_stop_selected_stops_one_the_others_hold_then_land(qtbot, three):
    win, panel, sm, uris = three
    _fly_until_all_move(qtbot, win, panel, sm, uris)
    panel.select(["a"])
    qtbot.mouseClick(panel.estop_one_btn, LEFT)
    wait_for(qtbot, win, lambda: {s.name: s.phase for s in panel.board.snapshot()}.get("b")
             in ("held", "landing", "completed", "cancelled"), 10000, "b held")
    with qtbot.waitSignal(panel.finished, timeout=30000) as sig:
        pass
    rep = sig.args[0]
    assert rep.status == "aborted", rep.lines()
    assert [e[1] for e in rep.vehicles["a"].failsafe_events][-1:] == ["estop"]
    assert any(e["kind"] == "vehicle_failsafe" and e["vehicle"] == "a" for e in rep.events)
    for name in ("b", "c"):  # held where they were, then their normal landing
        assert any("held" in n for n in rep.notes[name]), rep.notes
        assert not rep.vehicles[name].failsafe_events, rep.vehicles[name].lines()
    for name, (motors, z) in zip(NAMES, _after(uris)):
        assert motors == [0.0] * 4 and z < 0.05, (name, motors, z)
