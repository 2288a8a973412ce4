"""Tune panel: the stages of ``cfindi tune`` on the connected vehicle (the logic is
:class:`cfindi.tune.TuneRun`; this panel only binds): progress, the plot of each flight, the
parameter diff with Confirm / Reject, the before/after table; Cancel lands the flight."""
from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import numpy as np
from PySide6 import QtCore, QtWidgets

from cfindi.plotting import Curve, Panel
from cfindi.ui.context import AppContext, default_out_dir, fresh_path
from cfindi.ui.widgets.figure_view import FigureView

#: seconds the tune waits for Confirm / Reject before it refuses the upload
CONFIRM_TIMEOUT_S = 600.0


def flight_figure(log_path: str, title: str) -> tuple[str, list[Panel]]:
    """Position vs reference (NED, up = -z) of one flight log of the tune."""
    from cfindi.logs import read_log

    log = read_log(log_path)
    panels = []
    for axis, col, ref in (("x", "stateEstimate.x", "host.ref_n"),
                           ("height", "stateEstimate.z", "host.ref_d")):
        t, y = log.series(col)
        tr, r = log.series(ref)
        sign = -1.0 if axis == "height" else 1.0   # the reference is NED, the estimate ENU
        panels.append(Panel([Curve(t - t[0], y, f"{axis} measured"),
                             Curve(tr - t[0], sign * r, f"{axis} reference", dashed=True)],
                            ylabel=f"{axis} [m]", title=f"{title}: {axis}"))
    return title, panels


class TunePanel(QtWidgets.QWidget):
    """Start / cancel a tune, follow its stages, confirm the upload."""

    event = QtCore.Signal(object)        #: TuneEvent (queued from the tune thread)
    diff_ready = QtCore.Signal(object)   #: rows to confirm
    finished = QtCore.Signal(object)     #: TuneReport

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.ctx = ctx
        self.run: Any = None
        self.report: Any = None
        self._decision = threading.Event()
        self._accepted = False
        lay = QtWidgets.QVBoxLayout(self)
        row = QtWidgets.QHBoxLayout()
        self.mode = QtWidgets.QComboBox()
        self.mode.addItems(["onboard", "offboard"])
        self.start_btn = QtWidgets.QPushButton("Start tune")
        self.cancel_btn = QtWidgets.QPushButton("Cancel (land)")
        self.cancel_btn.setEnabled(False)
        for w in (QtWidgets.QLabel("mode"), self.mode, self.start_btn, self.cancel_btn):
            row.addWidget(w)
        lay.addLayout(row)
        self.progress = QtWidgets.QProgressBar()
        self.progress.setRange(0, 7)
        self.stage_lbl = QtWidgets.QLabel("idle")
        lay.addWidget(self.progress)
        lay.addWidget(self.stage_lbl)
        self.log = QtWidgets.QPlainTextEdit()
        self.log.setReadOnly(True)
        self.log.setMaximumBlockCount(2000)
        lay.addWidget(self.log, 1)
        self.figure = FigureView()
        self.figure.setMinimumHeight(240)
        lay.addWidget(self.figure, 2)
        self.diff = QtWidgets.QTableWidget(0, 5)
        self.diff.setHorizontalHeaderLabels(["parameter", "current", "estimate ± 95 %", "status",
                                             "proposed"])
        lay.addWidget(self.diff, 1)
        row2 = QtWidgets.QHBoxLayout()
        self.confirm_btn = QtWidgets.QPushButton("Confirm upload")
        self.reject_btn = QtWidgets.QPushButton("Reject")
        for b in (self.confirm_btn, self.reject_btn):
            b.setEnabled(False)
            row2.addWidget(b)
        lay.addLayout(row2)
        self.table = QtWidgets.QTableWidget(0, 4)
        self.table.setHorizontalHeaderLabels(["criterion", "before", "after", "change"])
        lay.addWidget(self.table, 1)
        self.verdict_lbl = QtWidgets.QLabel("")
        lay.addWidget(self.verdict_lbl)
        self.start_btn.clicked.connect(lambda: self.start())
        self.cancel_btn.clicked.connect(self.cancel)
        self.confirm_btn.clicked.connect(lambda: self._decide(True))
        self.reject_btn.clicked.connect(lambda: self._decide(False))
        self.event.connect(self._on_event, QtCore.Qt.ConnectionType.QueuedConnection)
        self.diff_ready.connect(self._show_diff, QtCore.Qt.ConnectionType.QueuedConnection)
        self.finished.connect(self._on_finished, QtCore.Qt.ConnectionType.QueuedConnection)

    # -- actions --------------------------------------------------------------------------------
    def start(self, out: str | Path | None = None, safety: dict | None = None,
              reexcite: int = 1, validate_runs: int = 3, ident_flights: int = 2,
              validation: str | Path | None = None) -> None:
        """Start the tune on the connected vehicle (output under the GUI's out folder);
        ``validate_runs`` validation flights before and after, of ``validation`` (a mission
        file; default the shipped tune_validation.toml)."""
        from cfindi.tune import TuneOptions, TuneRun

        try:
            session = self.ctx.require_session()
        except Exception as exc:  # noqa: BLE001 - LinkError: shown to the user
            self.ctx.bridge.report_error("tune", str(exc))
            return
        if self.run is not None:
            self.ctx.bridge.report_error("tune", "a tune is already running")
            return
        out = Path(out) if out else fresh_path(default_out_dir("tune"), "tune")
        opts = TuneOptions(uri=session.vehicle.uri, out=out, mode=self.mode.currentText(),
                           safety=dict(safety or {}), reexcite=reexcite,
                           validate_runs=validate_runs, ident_flights=ident_flights,
                           **({} if validation is None else {"validation": Path(validation)}))
        self.run = TuneRun(opts, vehicle=session.vehicle, confirm=self._confirm)
        self.run.progress.connect(self.event.emit)
        self.log.clear()
        self.table.setRowCount(0)
        self.diff.setRowCount(0)
        self.verdict_lbl.setText("")
        self.progress.setValue(0)
        self.start_btn.setEnabled(False)
        self.cancel_btn.setEnabled(True)
        run = self.run
        threading.Thread(target=lambda: self.finished.emit(run.run()), name="tune",
                         daemon=True).start()

    def cancel(self) -> None:
        if self.run is not None:
            self.run.cancel()
            self._decide(False)

    def _confirm(self, rows: list[dict]) -> bool:   # tune thread: ask the UI, wait for it
        self._decision.clear()
        self.diff_ready.emit(rows)
        if not self._decision.wait(CONFIRM_TIMEOUT_S):
            return False
        return self._accepted

    def _decide(self, accept: bool) -> None:
        self._accepted = accept
        self.confirm_btn.setEnabled(False)
        self.reject_btn.setEnabled(False)
        self._decision.set()

    # -- UI thread ------------------------------------------------------------------------------
    def _on_event(self, ev: Any) -> None:
        from cfindi.tune import STAGES

        self.log.appendPlainText(ev.text)
        if ev.stage in STAGES:
            self.stage_lbl.setText(f"stage {ev.stage}: {ev.kind}")
            if ev.kind == "done":
                self.progress.setValue(STAGES.index(ev.stage) + 1)
                self._plot_stage(ev.stage)

    def _plot_stage(self, stage: str) -> None:
        data = self.run.data(stage) if self.run is not None else {}
        log = data.get("log") or (data.get("flights") or [{}])[-1].get("log")
        if not log:
            return
        try:
            self.figure.show_figure(*flight_figure(log, stage))
        except Exception as exc:  # noqa: BLE001 - a figure failure must not stop the tune
            self.log.appendPlainText(f"(no plot of {stage}: {exc})")

    def _show_diff(self, rows: list[dict]) -> None:
        self.diff.setRowCount(len(rows))
        for i, r in enumerate(rows):
            est = "–" if r["estimate"] is None or not np.isfinite(r["estimate"]) else \
                f"{r['estimate']:.5g} ± {r['ci95']:.2g}"
            for j, text in enumerate((r["name"], f"{r['current']:.5g}", est, r["status"]
                                      + (" (significant)" if r["significant"] else ""),
                                      f"{r['proposed']:.5g}")):
                self.diff.setItem(i, j, QtWidgets.QTableWidgetItem(text))
        self.confirm_btn.setEnabled(True)
        self.reject_btn.setEnabled(True)

    def _on_finished(self, rep: Any) -> None:
        self.report = rep
        self.run = None
        self.start_btn.setEnabled(True)
        self.cancel_btn.setEnabled(False)
        rows = rep.comparison
        self.table.setRowCount(len(rows))
        for i, r in enumerate(rows):
            change = r["change"] + ("" if r.get("judged", True) else " (not judged)")
            for j, text in enumerate((r["criterion"], f"{r['before']:.4g}", f"{r['after']:.4g}",
                                      change)):
                self.table.setItem(i, j, QtWidgets.QTableWidgetItem(text))
        self.verdict_lbl.setText(f"tune {rep.status}: {rep.verdict} (exit {rep.exit_code})"
                                 + (f" - {rep.reason}" if rep.reason else ""))
        self.ctx.bridge.log(f"tune {rep.status}: {rep.verdict}; report {rep.out}/tune_report.md")
