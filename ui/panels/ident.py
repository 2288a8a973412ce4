"""Identification panel: fly the identification mission or load a log, run the estimators
(``cfindi.ident``: effectiveness eq 3.10, actuator eq 3.11, thrust map eq 3.17) in a worker,
view the fits (thesis Figs 3-5, 3-7, 3-8), accept the results into the INDI panel, save a
parameter file (``cfindi.ident.paramfile``) and upload.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from PySide6 import QtCore, QtWidgets

from cfindi.errors import CfindiError
from cfindi.ui.context import AppContext
from cfindi.ui.panels.recorded_flight import fly_while_recording, mission_and_recorder
from cfindi.ui.viewmodels.ident_figures import actuator_figure, effectiveness_figures, thrust_map_figure
from cfindi.ui.widgets.browse_button import browse_button
from cfindi.ui.widgets.figure_view import FigureView

#: the identification flight of `cfindi tune` (excitation per axis + thrust steps: feeds every
#: estimator; missions/identification.toml has no clean thrust steps)
IDENT_MISSION = Path(__file__).resolve().parents[2] / "missions" / "tune_identification.toml"


def run_estimators(progress: Any, path: str, which: list[str],
                   use_fitted_tau: bool = True) -> dict[str, Any]:
    """Worker: read the log and run each selected estimator; one failing does not stop the rest.

    The actuator estimate runs first; with ``use_fitted_tau`` its fitted T is the actuator model
    of the other two (the thesis' order, 3.3.2 before 3.3.3); otherwise they use the log's
    ``ctrlINDI.act_dyn_*`` (the estimators' default).

    Returns ``{"log": FlightLog, "results": {name: result}, "errors": {name: message}}``.
    """
    from cfindi.ident.actuator import estimate_actuator
    from cfindi.ident.effectiveness import estimate_effectiveness
    from cfindi.ident.thrust_map import estimate_thrust_map
    from cfindi.logs import read_log

    fns = {"effectiveness": estimate_effectiveness, "actuator": estimate_actuator,
           "thrust-map": estimate_thrust_map}
    progress(0.05, f"reading {path}")
    log = read_log(path)
    results: dict[str, Any] = {}
    errors: dict[str, str] = {}
    order = sorted(which, key=lambda n: n != "actuator")
    for i, name in enumerate(order):
        progress(0.1 + 0.9 * i / max(len(order), 1), name)
        kwargs: dict[str, Any] = {}
        if name != "actuator" and use_fitted_tau and "actuator" in results:
            kwargs["tau"] = results["actuator"].tau_fit
        try:
            results[name] = fns[name](log, **kwargs)
        except CfindiError as exc:
            errors[name] = str(exc)
    progress(1.0, "done")
    return {"log": log, "results": results, "errors": errors}


class IdentPanel(QtWidgets.QWidget):
    """Log -> estimators -> fits -> accept / save / upload."""

    estimated = QtCore.Signal(object)  #: the dict returned by :func:`run_estimators`

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.ctx = ctx
        self.path = QtWidgets.QLineEdit()
        self.path.setPlaceholderText("flight log (cfindi CSV + sidecar, cfclient CSV, usdlog)")
        browse = browse_button(self, "Load log…", self.path, "Flight log", "",
                               "logs (*.csv *.bin *.log);;all (*)")
        self.fly_btn = QtWidgets.QPushButton("Fly identification mission")
        self.fly_btn.setToolTip(str(IDENT_MISSION))
        self.checks = {n: QtWidgets.QCheckBox(n) for n in ("effectiveness", "actuator", "thrust-map")}
        for c in self.checks.values():
            c.setChecked(True)
        self.use_tau = QtWidgets.QCheckBox("use the fitted actuator T for G1/G2 and K_cmd")
        self.use_tau.setChecked(True)
        self.run_btn = QtWidgets.QPushButton("Run estimators")
        self.progress = QtWidgets.QProgressBar()
        self.progress.setRange(0, 100)
        self.summary = QtWidgets.QPlainTextEdit()
        self.summary.setReadOnly(True)
        self.summary.setMaximumHeight(150)
        self.figure_box = QtWidgets.QComboBox()
        self.figure = FigureView()
        self.figure.setMinimumHeight(320)
        self.accept_btn = QtWidgets.QPushButton("Accept → INDI panel")
        self.accept_upload_btn = QtWidgets.QPushButton("Accept and upload")
        self.save_btn = QtWidgets.QPushButton("Save parameter file…")
        for b in (self.accept_btn, self.accept_upload_btn, self.save_btn):
            b.setEnabled(False)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.path, 1)
        row.addWidget(browse)
        row2 = QtWidgets.QHBoxLayout()
        for c in self.checks.values():
            row2.addWidget(c)
        row2.addWidget(self.run_btn)
        row3 = QtWidgets.QHBoxLayout()
        for b in (self.accept_btn, self.accept_upload_btn, self.save_btn):
            row3.addWidget(b)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addLayout(row)
        lay.addWidget(self.fly_btn)
        lay.addLayout(row2)
        lay.addWidget(self.use_tau)
        lay.addWidget(self.progress)
        lay.addWidget(self.summary)
        lay.addWidget(self.figure_box)
        lay.addWidget(self.figure, 1)
        lay.addLayout(row3)
        self.run_btn.clicked.connect(self.run_clicked)
        self.fly_btn.clicked.connect(self.fly_clicked)
        self.figure_box.currentIndexChanged.connect(self._show_figure)
        self.accept_btn.clicked.connect(lambda: self.accept())
        self.accept_upload_btn.clicked.connect(lambda: self.accept(upload=True))
        self.save_btn.clicked.connect(self._save_dialog)
        ctx.tasks.progress.connect(self._progress)
        self.outcome: dict[str, Any] | None = None
        self.figures: list[tuple[str, list]] = []

    # ---- source -----------------------------------------------------------------------------
    def fly_clicked(self) -> None:
        """Fly the identification mission with the flight panel's mission box while the log
        recording panel records what the estimators need; the recording is then loaded."""
        pair = mission_and_recorder(self.ctx, "identification")
        if pair is None:
            return

        def saved(path: Any, _report: Any) -> None:
            self.path.setText(str(path))
            self.summary.setPlainText(f"identification flight recorded to {path}\n"
                                      "choose the estimators and press Run")

        def finished(report: Any) -> None:
            self.ctx.bridge.log(f"identification flight {report.status}"
                                + (f" ({report.reason})" if report.reason else ""))

        fly_while_recording(*pair, IDENT_MISSION, saved, finished)

    # ---- estimation -------------------------------------------------------------------------
    def run_clicked(self) -> None:
        """Run the selected estimators on the log in a worker."""
        path = self.path.text().strip()
        which = [n for n, c in self.checks.items() if c.isChecked()]
        if not path or not which:
            self.ctx.bridge.report_error("identification", "choose a log and at least one estimator")
            return
        self.run_btn.setEnabled(False)
        self.progress.setValue(0)
        self.ctx.tasks.run("identification", run_estimators, path, which, self.use_tau.isChecked(),
                           on_done=self._done,
                           on_error=self._failed)

    def _progress(self, name: str, frac: float, text: str) -> None:
        if name == "identification":
            self.progress.setValue(int(100 * frac))

    def _failed(self, message: str) -> None:
        self.run_btn.setEnabled(True)
        self.summary.setPlainText("failed: " + message)

    def _done(self, outcome: dict[str, Any]) -> None:
        self.run_btn.setEnabled(True)
        self.outcome = outcome
        res, errs = outcome["results"], outcome["errors"]
        lines = [f"log: {self.path.text()} ({len(outcome['log'])} rows, "
                 f"{outcome['log'].duration:.1f} s)"]
        self.figures = []
        if "effectiveness" in res:
            r = res["effectiveness"]
            d = r.to_dict()["firmware"]
            lines += [f"{k} = {v['value']:.5g} ± {v['ci95']:.2g}" for k, v in d.items()]
            self.figures += effectiveness_figures(r)
        if "actuator" in res:
            r = res["actuator"]
            lines.append(f"T = {r.tau_fit * 1e3:.2f} ± {r.tau_fit_ci95 * 1e3:.2f} ms (eq 3.11 fit), "
                         f"{r.tau_63 * 1e3:.2f} ms (63.2 %) -> ctrlINDI.act_dyn_* = {r.act_dyn:.5f}")
            self.figures.append(actuator_figure(r))
        if "thrust-map" in res:
            r = res["thrust-map"]
            lines.append(f"K_cmd = {r.k_cmd:.5g} ± {r.k_cmd_ci95:.2g} (m/s²)/unit, R² {r.r2:.3f} "
                         "(compile-time K_thr in the firmware: offboard thrust map only)")
            self.figures.append(thrust_map_figure(r))
        for name, msg in errs.items():
            lines.append(f"{name}: FAILED — {msg}")
            self.ctx.bridge.report_error(f"identification {name}", msg.splitlines()[0])
        self.summary.setPlainText("\n".join(lines))
        self.figure_box.blockSignals(True)
        self.figure_box.clear()
        self.figure_box.addItems([t for t, _ in self.figures])
        self.figure_box.blockSignals(False)
        if self.figures:
            self._show_figure(0)
        have = bool(self.accepted_params())
        for b in (self.accept_btn, self.accept_upload_btn, self.save_btn):
            b.setEnabled(have)
        self.estimated.emit(outcome)

    def _show_figure(self, index: int) -> None:
        if 0 <= index < len(self.figures):
            self.figure.show_figure(*self.figures[index])

    # ---- results ------------------------------------------------------------------------------
    def accepted_params(self) -> dict[str, float]:
        """Uploadable firmware values of the last estimation (G1/G2 and act_dyn)."""
        if not self.outcome:
            return {}
        out: dict[str, float] = {}
        for name in ("effectiveness", "actuator"):
            r = self.outcome["results"].get(name)
            if r is not None:
                out.update(r.fw_params())
        return out

    def accept(self, upload: bool = False) -> None:
        """Copy the results into the INDI panel's new values (and upload them)."""
        indi = self.ctx.extras.get("indi_panel")
        params = self.accepted_params()
        if indi is None or not params:
            self.ctx.bridge.report_error("identification", "nothing to accept")
            return
        for k, v in params.items():
            indi.set_new_value(k, v)
        self.ctx.bridge.log(f"identification: {len(params)} value(s) copied to the INDI panel")
        if upload:
            indi.upload_clicked()

    def save_file(self, path: str) -> None:
        """Write the results as a parameter TOML (uploadable; K_cmd as not_uploadable)."""
        from cfindi.ident.paramfile import write_params

        res = (self.outcome or {}).get("results", {})
        ci: dict[str, float] = {}
        if "effectiveness" in res:
            ci.update({k: v["ci95"] for k, v in res["effectiveness"].to_dict()["firmware"].items()})
        if "actuator" in res:
            ci.update({k: res["actuator"].act_dyn_ci95 for k in res["actuator"].fw_params()})
        extra = {"K_thr": res["thrust-map"].k_cmd} if "thrust-map" in res else {}
        try:
            write_params(path, self.accepted_params(), ci95=ci, not_uploadable=extra,
                         source=self.path.text(), estimator="gui", merge=False)
        except CfindiError as exc:
            self.ctx.bridge.report_error("identification save", str(exc))
            return
        self.ctx.bridge.log(f"identification: parameters written to {path}")

    def _save_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Save parameters", "ident.toml",
                                                        "TOML (*.toml)")
        if path:
            self.save_file(path)
