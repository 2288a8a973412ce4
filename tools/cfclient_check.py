"""Drive UNMODIFIED cfclient (PyPI cfclient==2026.8.1) offscreen against a running mock.

Run with cfclient's own venv, not the project's (cfclient pins its own Qt/cflib):

    python3 -m venv /tmp/cfc && /tmp/cfc/bin/pip install -q cfclient==2026.8.1
    .venv/bin/cfindi mock --port 19850 --controller 3 &
    /tmp/cfc/bin/python tools/cfclient_check.py [--uri udp://127.0.0.1:19850]

It builds cfclient's real main window (`cfclient.ui.main.MainUI`, as `cfclient.gui.main`
does), lets its startup scan list the mock, selects the URI in its interface combo box,
clicks its connect button, waits (Qt event loop + deadlines, no sleeps as synchronisation)
until the window title says connected and the Flight tab shows battery voltage, pose and
motor/thrust values, then clicks the Flight tab's Take-off button, checks that the vehicle
climbed (cfclient's displayed estimated z, and the mock's ground truth `sim.z` logged over
the same cflib link), clicks Land, disconnects, and prints a JSON summary. Screenshots go
to test-artifacts/cfclient/. Exit code 0 only if every check passed.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

# cfclient reads its config dir at import time: use a fresh one (no stale TOC cache, no saved URI).
_CFG = tempfile.mkdtemp(prefix="cfclient_cfg_")
os.environ["XDG_CONFIG_HOME"] = _CFG
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from PyQt6.QtWidgets import QApplication  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ART = ROOT / "test-artifacts" / "cfclient"


def _pump(app: QApplication, pred: Callable[[], bool], timeout: float) -> float | None:
    """Run the Qt event loop until pred() is true; return the seconds it took, None on timeout."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        app.processEvents()
        if pred():
            return time.monotonic() - t0
        app.processEvents()
        QApplication.instance().thread().msleep(5)  # yield the GIL to cflib's threads between polls
    return None


def _float(text: str) -> float | None:
    try:
        return float(text.strip().rstrip("%"))
    except ValueError:
        return None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uri", default="udp://127.0.0.1:19850")
    ap.add_argument("--reboot-first", action="store_true",
                    help="write the mock-only param sim.reboot=1 first (a mock reused after an "
                         "earlier cflib session keeps priority CRTP from close_link's zero setpoint, "
                         "as the fw does, and then ignores cfclient's high-level take-off)")
    ap.add_argument("--climb", type=float, default=0.4, help="minimum climb [m] after take-off")
    args = ap.parse_args()
    ART.mkdir(parents=True, exist_ok=True)

    app = QApplication(sys.argv)
    app.setStyle("Fusion")
    import cfclient
    from cfclient.ui.main import MainUI
    from cfclient.ui.tabs.FlightTab import FlightTab
    from cflib.crazyflie.log import LogConfig

    out: dict = {"cfclient": cfclient.VERSION, "uri": args.uri, "config_dir": _CFG, "checks": {}}
    checks = out["checks"]

    def check(name: str, ok: bool, **vals) -> bool:
        checks[name] = {"ok": bool(ok), **vals}
        return ok

    w = MainUI()
    w.resize(1400, 1000)
    w.show()
    w.set_default_theme()
    combo = w.interfaceCombo
    items = lambda: [combo.itemText(i) for i in range(combo.count())]  # noqa: E731
    dt = _pump(app, lambda: args.uri in items(), 10.0)
    if not check("scan_lists_mock", dt is not None, combo=items(), seconds=dt):
        return _finish(out, w, app)
    combo.setCurrentIndex(items().index(args.uri))

    t_click = time.monotonic()
    w.connectButton.click()
    dt_conn = _pump(app, lambda: w.windowTitle().startswith("Connected on"), 10.0)
    check("connected", dt_conn is not None, title=w.windowTitle(), seconds=dt_conn)
    dt_full = _pump(app, lambda: w.cf.param.is_updated, 10.0)
    check("fully_connected", dt_full is not None,
          seconds_from_click=None if dt_full is None else time.monotonic() - t_click)
    if dt_conn is None or dt_full is None:
        return _finish(out, w, app)

    flight = next(t for t in w.loaded_tab_toolboxes.values() if isinstance(t, FlightTab))
    w.tab_widget.setCurrentWidget(flight)  # its log callbacks only update while visible

    # Ground truth from the mock over the same (unmodified) cflib link cfclient uses.
    truth: dict = {"z": None, "zmax": -1e9, "trace": []}

    def _truth_cb(_ts, data, _conf):
        truth["z"] = data["sim.z"]
        truth["zmax"] = max(truth["zmax"], data["sim.z"])
        truth["trace"].append((time.monotonic(), data["sim.t"], data["sim.z"],
                               data["ctrltarget.z"], data["sim.lag"]))

    lc = LogConfig("check_truth", 50)
    for name in ("sim.z", "sim.t", "ctrltarget.z", "sim.lag"):
        lc.add_variable(name, "float")
    w.cf.log.add_config(lc)
    lc.data_received_cb.add_callback(_truth_cb)
    lc.start()

    if args.reboot_first:
        w.cf.param.set_value("sim.reboot", 1)
        _pump(app, lambda: truth["z"] is not None and truth["trace"][-1][1] < 1.0, 5.0)
        out["rebooted_first"] = True
    volts = lambda: _float(w._aff_volts.text())  # noqa: E731
    ok = _pump(app, lambda: (volts() or 0) > 3.0, 5.0)
    # The bar's range is 3400..4180 mV (cfclient main.ui); QProgressBar ignores values outside it.
    check("battery_shown", ok is not None, volts_label=w._aff_volts.text(),
          battery_bar_mV=w.batteryBar.value(), bar_range=[w.batteryBar.minimum(), w.batteryBar.maximum()])
    pose_names = ["estimateX", "estimateY", "estimateZ", "estimateRoll", "estimatePitch", "estimateYaw"]
    pose = lambda: {n: getattr(flight, n).text() for n in pose_names}  # noqa: E731
    ok = _pump(app, lambda: all(_float(v) is not None for v in pose().values()), 5.0)
    check("pose_shown", ok is not None, **pose())
    ok = _pump(app, lambda: _float(flight.estimateThrust.text()) is not None, 5.0)
    check("motors_block_shown", ok is not None, thrust_label=flight.estimateThrust.text(),
          motors=[getattr(flight, f"actualM{i}").value() for i in range(1, 5)],
          supervisor=flight._supervisor_state.text(), arm_button=flight.armButton.text())
    ok = _pump(app, lambda: flight.commanderBox.isEnabled()
               and flight.commanderTakeOffButton.isEnabled(), 5.0)
    check("takeoff_enabled", ok is not None, tooltip=flight.commanderBox.toolTip())
    check("not_locked_before_takeoff", not flight._supervisor_info_bitfield & 0x40,
          bitfield=flight._supervisor_info_bitfield)
    _pump(app, lambda: truth["z"] is not None, 2.0)
    z0 = truth["z"]
    w.grab().save(str(ART / "connected.png"))
    if ok is None or z0 is None:
        return _finish(out, w, app)

    t_to = time.monotonic()
    flight.commanderTakeOffButton.click()
    target = z0 + args.climb
    dt = _pump(app, lambda: (truth["z"] or 0) > target, 8.0)
    est_z = _float(flight.estimateZ.text())
    # hold: let the 1 s take-off trajectory finish and settle, then read what cfclient shows
    _pump(app, lambda: time.monotonic() - t_to > 5.0, 6.0)
    motors = [getattr(flight, f"actualM{i}").value() for i in range(1, 5)]
    est_z = _float(flight.estimateZ.text())
    check("takeoff_climbed", dt is not None and est_z is not None and est_z > target - 0.05,
          z_before=z0, sim_z_after_5s=truth["z"], sim_z_max=truth["zmax"],
          displayed_estimateZ=flight.estimateZ.text(), wall_seconds_to_climb=dt,
          ctrltarget_z_after_5s=truth["trace"][-1][3], sim_lag_ms=truth["trace"][-1][4])
    tr = [r for r in truth["trace"] if r[0] >= t_to]
    if tr:  # sim-time view of the climb (independent of wall-clock load on the shared cores)
        t_sim0 = tr[0][1]
        first = lambda f: next((round(r[1] - t_sim0, 3) for r in tr if f(r)), None)  # noqa: E731
        out["climb_sim_time"] = {"target_moves_s": first(lambda r: r[3] > z0 + 0.01),
                                 "target_above_90pct_s": first(lambda r: r[3] > z0 + 0.45),
                                 "z_above_0.05_s": first(lambda r: r[2] > z0 + 0.05),
                                 "z_above_90pct_s": first(lambda r: r[2] > z0 + 0.45),
                                 "wall_minus_sim_s": round((tr[-1][0] - tr[0][0]) - (tr[-1][1] - t_sim0), 3)}
    vb = volts()
    check("battery_bar_follows", vb is None or not 3.4 <= vb <= 4.18
          or abs(w.batteryBar.value() - int(vb * 1000)) <= 1, volts_label=w._aff_volts.text(),
          battery_bar_mV=w.batteryBar.value())
    check("motors_running", min(motors) > 0, motors=motors, thrust_label=flight.estimateThrust.text(),
          supervisor=flight._supervisor_state.text())
    w.grab().save(str(ART / "after_takeoff.png"))

    flight.commanderLandButton.click()
    dt = _pump(app, lambda: (truth["z"] if truth["z"] is not None else 9) < z0 + 0.05, 10.0)
    check("landed", dt is not None, sim_z=truth["z"], seconds=dt)
    # Wait until the mock's supervisor (supervisor.info in cfclient's Motors block) no longer
    # reports flying (fw isFlying: 2 s without thrust), then check it did not lock.
    bits = lambda: flight._supervisor_info_bitfield  # noqa: E731
    dt = _pump(app, lambda: not bits() & 0x10, 8.0)
    check("supervisor_landed_not_locked", dt is not None and not bits() & 0x40,
          bitfield=bits(), seconds_after_touchdown=dt, label=flight._supervisor_state.text(),
          arm_button=flight.armButton.text())
    return _finish(out, w, app, connected=True)


def _finish(out: dict, w, app: QApplication, connected: bool = False) -> int:
    if connected:
        w.connectButton.click()  # cfclient's disconnect
        dt = _pump(app, lambda: w.windowTitle() == "Not connected", 5.0)
        out["checks"]["disconnected"] = {"ok": dt is not None, "title": w.windowTitle()}
    out["screenshots"] = sorted(str(p) for p in ART.glob("*.png"))
    out["all_ok"] = all(c["ok"] for c in out["checks"].values())
    print(json.dumps(out, indent=1))
    w.cf.close_link()
    return 0 if out["all_ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
