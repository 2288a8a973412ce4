"""Disturbance panel: attach/remove a mass or set the wind on the mock (its ``sim.*`` params),
then the measured vs predicted vertical acceleration (thesis Fig 4-2) with its NRMSE.

Injection writes the mock-only parameters named in ``cfindi.fw.link_names`` through the link
(typed, read back). The analysis is ``cfindi.analysis.disturbance.analyze_disturbance`` on a
flight log: the log of the disturbance mission (flown with the mission box), a GUI recording
(the injections are written into it as ``mass_attach`` / ``mass_remove`` events), or any file.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from PySide6 import QtCore, QtWidgets

from cfindi.errors import CfindiError
from cfindi.fw import link_names as N
from cfindi.plotting import Curve, Panel
from cfindi.ui.context import AppContext
from cfindi.ui.panels.recorded_flight import fly_while_recording, mission_and_recorder
from cfindi.ui.widgets.browse_button import browse_button
from cfindi.ui.widgets.figure_view import FigureView

DIST_MISSION = Path(__file__).resolve().parents[2] / "missions" / "disturbance.toml"


def _spin(lo: float, hi: float, val: float, suffix: str) -> QtWidgets.QDoubleSpinBox:
    s = QtWidgets.QDoubleSpinBox()
    s.setRange(lo, hi)
    s.setDecimals(2)
    s.setValue(val)
    s.setSuffix(suffix)
    return s


def fig_4_2(res: Any, margin_s: float = 0.5) -> tuple[str, list[Panel]]:
    """The Fig 4-2 curves of a ``DisturbanceResult`` (same content as ``plot_disturbance``)."""
    t0, t1 = res.events[0].t - margin_s, res.events[-1].t + 2.0
    w = (res.t >= t0) & (res.t <= t1)
    t = res.t[w]
    title = "Fig 4-2: " + ", ".join(f"{e.kind} t={e.t:.2f} s NRMSE {100 * e.nrmse:.1f} %"
                                    for e in res.events)
    return title, [Panel([Curve(t, res.measured[w], "measured (raw)", color="#BBBBBB", width=1.0),
                          Curve(t, res.measured_f[w], "measured, filtered H", color="#0072B2"),
                          Curve(t, res.predicted_f[w], "predicted (derived loop)", color="#D55E00",
                                dashed=True),
                          Curve(t, res.reference[w], "reference v̇_ref", color="#CC79A7")],
                         ylabel="v̇_z NED [m/s²]", title="vertical acceleration, mass disturbance")]


class DisturbancePanel(QtWidgets.QWidget):
    """Live injection on the mock + Fig 4-2 analysis of a log."""

    analysed = QtCore.Signal(object)  #: DisturbanceResult

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.ctx = ctx
        self.mass = _spin(0.0, 50.0, 5.0, " g")
        self.attach_btn = QtWidgets.QPushButton("Attach mass")
        self.remove_btn = QtWidgets.QPushButton("Remove mass")
        self.wind = [_spin(-5.0, 5.0, 0.0, " m/s") for _ in range(3)]
        self.wind_btn = QtWidgets.QPushButton("Set wind")
        self.calm_btn = QtWidgets.QPushButton("Calm")
        self.path = QtWidgets.QLineEdit()
        self.path.setPlaceholderText("flight log with mass events")
        browse = browse_button(self, "…", self.path, "Flight log", "", "CSV (*.csv)")
        self.fly_btn = QtWidgets.QPushButton("Fly disturbance mission")
        self.analyse_btn = QtWidgets.QPushButton("Analyse (Fig 4-2)")
        self.result_lbl = QtWidgets.QLabel("")
        self.result_lbl.setWordWrap(True)
        self.figure = FigureView()
        self.figure.setMinimumHeight(260)
        inj = QtWidgets.QGroupBox("Inject on the mock (sim.*; firmware world frame, z up)")
        g = QtWidgets.QGridLayout(inj)
        g.addWidget(QtWidgets.QLabel("mass"), 0, 0)
        g.addWidget(self.mass, 0, 1)
        g.addWidget(self.attach_btn, 0, 2)
        g.addWidget(self.remove_btn, 0, 3)
        for i, (lbl, w) in enumerate(zip("xyz", self.wind)):
            g.addWidget(QtWidgets.QLabel(f"wind {lbl}"), 1 + i // 2, 2 * (i % 2))
            g.addWidget(w, 1 + i // 2, 2 * (i % 2) + 1)
        g.addWidget(self.wind_btn, 3, 0, 1, 2)
        g.addWidget(self.calm_btn, 3, 2, 1, 2)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.path, 1)
        row.addWidget(browse)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(inj)
        lay.addLayout(row)
        lay.addWidget(self.fly_btn)
        lay.addWidget(self.analyse_btn)
        lay.addWidget(self.result_lbl)
        lay.addWidget(self.figure, 1)
        self.attach_btn.clicked.connect(lambda: self.set_mass(self.mass.value() / 1000.0))
        self.remove_btn.clicked.connect(lambda: self.set_mass(0.0))
        self.wind_btn.clicked.connect(lambda: self.set_wind([w.value() for w in self.wind]))
        self.calm_btn.clicked.connect(lambda: self.set_wind([0.0, 0.0, 0.0]))
        self.fly_btn.clicked.connect(self.fly_clicked)
        self.analyse_btn.clicked.connect(lambda: self.analyse_clicked())
        self.attached_kg = 0.0
        self._n = 0
        self.result: Any = None

    # ---- injection ----------------------------------------------------------------------------
    def _write(self, name: str, values: dict[str, float], event: tuple[str, dict] | None) -> None:
        try:
            session = self.ctx.require_session()
        except CfindiError as exc:
            self.ctx.bridge.report_error(name, str(exc))
            return
        if not set(values) <= set(session.param_names()):
            self.ctx.bridge.report_error(name, "the vehicle has no sim.* parameters "
                                         "(disturbance injection works on the mock only)")
            return
        t_host = time.monotonic()

        def work(progress: Any) -> dict[str, float]:
            return {k: session.vehicle.params.set(k, v) for k, v in values.items()}

        def done(back: dict[str, float]) -> None:
            self.ctx.bridge.log(f"{name}: " + ", ".join(f"{k} = {v:g}" for k, v in back.items()))
            rec = self.ctx.extras.get("recording")
            if rec is not None and event is not None:
                rec.event(t_host, event[0], **event[1])

        self._n += 1
        self.ctx.tasks.run(f"{name} #{self._n}", work, on_done=done)

    def set_mass(self, kg: float) -> None:
        """Attached mass [kg] on the mock (0 removes it)."""
        prev, self.attached_kg = self.attached_kg, kg
        ev = ("mass_attach", {"mass_kg": kg - prev}) if kg > prev else \
            ("mass_remove", {"mass_kg": prev - kg}) if kg < prev else None
        self._write("mass", {N.SIM_ADD_MASS: kg}, ev)

    def set_wind(self, enu: list[float]) -> None:
        """Wind [m/s] in the firmware world frame (the mock's ``sim.wind*``)."""
        self._write("wind", dict(zip(N.SIM_WIND, enu)), ("wind", {"wind_fw": list(enu)}))

    # ---- analysis -------------------------------------------------------------------------------
    def fly_clicked(self) -> None:
        """Fly the disturbance mission (mission box, onboard INDI) while the log-recording panel
        records what the analysis needs; then analyse that recording with the mission's mass
        events (both logs are on the Crazyflie's clock)."""
        pair = mission_and_recorder(self.ctx, "disturbance")
        if pair is None:
            return
        mode = self.ctx.extras.get("mode_box")
        if mode is not None and mode.currentData() != "onboard":
            mode.setCurrentIndex(mode.findData("onboard"))
            self.ctx.bridge.log("disturbance: flying onboard INDI (the analysis needs the "
                                "firmware's posCtrlIndi.accRef_z)")

        def saved(path: Any, report: Any) -> None:
            self.path.setText(str(path))
            self.analyse_clicked(events_log=report.log or None)

        fly_while_recording(*pair, DIST_MISSION, saved)

    def analyse_clicked(self, events_log: str | None = None) -> None:
        """Run the disturbance analysis on the log in a worker; ``events_log``: take the mass
        events from that log (e.g. the mission runner's) instead of the analysed log's sidecar."""
        path = self.path.text().strip()
        if not path:
            self.ctx.bridge.report_error("disturbance", "choose a flight log first")
            return
        from cfindi.analysis.disturbance import analyze_disturbance
        from cfindi.logs import read_log

        def work(progress: Any) -> Any:
            kw: dict[str, Any] = {}
            if events_log:
                ev = [e for e in read_log(events_log).events()
                      if e.get("kind") in ("mass_attach", "mass_remove")]
                on = [e for e in ev if e["kind"] == "mass_attach"]
                off = [e for e in ev if e["kind"] == "mass_remove"]
                if on:
                    kw = {"mass_kg": float(on[0].get("mass_kg", 0.0)), "t_on": float(on[0]["t"])}
                    if off:
                        kw["t_off"] = float(off[0]["t"])
            return analyze_disturbance(read_log(path), **kw)

        self.analyse_btn.setEnabled(False)
        self.ctx.tasks.run("disturbance", work, on_done=self._done,
                           on_error=lambda m: (self.analyse_btn.setEnabled(True),
                                               self.result_lbl.setText("failed: " + m)))

    def _done(self, res: Any) -> None:
        self.analyse_btn.setEnabled(True)
        self.result = res
        self.result_lbl.setText(
            f"NRMSE (measured vs predicted, filtered) {100 * res.nrmse:.1f} % worst event; " + "; ".join(
                f"{e.kind} at {e.t:.2f} s: d = {e.d:+.3f} m/s², NRMSE {100 * e.nrmse:.1f} %, "
                f"recovery {e.recovery_s:.2f} s (predicted {e.recovery_pred_s:.2f} s)"
                for e in res.events))
        self.figure.show_figure(*fig_4_2(res))
        if not np.isfinite(res.nrmse):
            self.ctx.bridge.report_error("disturbance", "NRMSE is not finite")
        self.analysed.emit(res)
