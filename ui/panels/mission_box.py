"""Mission box (inside the flight panel): load a mission file, run it on the connected vehicle in
the selected INDI mode with live progress, show the pass/fail report.

Binds to ``cfindi.mission``: ``load_mission`` (validated before anything is sent),
``MissionRunner(mission, vehicle=..., mode=..., gains=..., out_dir=...)``, its ``progress`` signal
(forwarded through the bridge) and its :class:`MissionReport`.
"""
from __future__ import annotations

from typing import Any

from PySide6 import QtCore, QtWidgets

from cfindi.errors import CfindiError
from cfindi.ui.context import AppContext, default_out_dir, fresh_path
from cfindi.ui.widgets.browse_button import browse_button


class MissionBox(QtWidgets.QGroupBox):
    """Run a mission file; ``mode_box`` is the flight panel's onboard/offboard selector."""

    progress_event = QtCore.Signal(object)   #: cfindi.mission.runner.Progress (UI thread)
    finished = QtCore.Signal(object)         #: MissionReport

    def __init__(self, ctx: AppContext, mode_box: QtWidgets.QComboBox,
                 parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__("Mission", parent)
        self.ctx = ctx
        self.mode_box = mode_box
        self.path = QtWidgets.QLineEdit()
        self.path.setPlaceholderText("mission TOML, e.g. missions/hover.toml")
        browse = browse_button(self, "…", self.path, "Mission file", "missions", "TOML (*.toml)")
        self.run_btn = QtWidgets.QPushButton("Run mission")
        self.cancel_btn = QtWidgets.QPushButton("Cancel (lands)")
        self.cancel_btn.setEnabled(False)
        self.plots_btn = QtWidgets.QPushButton("Save report plots (PNG)")
        self.plots_btn.setEnabled(False)
        self.plots_btn.setToolTip("cfindi.mission report figures; rendered on the UI thread "
                                  "(pyqtgraph offscreen), takes about a second")
        self.bar = QtWidgets.QProgressBar()
        self.bar.setRange(0, 100)
        self.step_lbl = QtWidgets.QLabel("")
        self.result_lbl = QtWidgets.QLabel("")
        self.result_lbl.setObjectName("missionResult")
        self.report_view = QtWidgets.QTreeWidget()
        self.report_view.setHeaderLabels(["step / criterion", "pass", "value", "limit", "detail"])
        self.report_view.setMinimumHeight(140)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.path, 1)
        row.addWidget(browse)
        btns = QtWidgets.QHBoxLayout()
        btns.addWidget(self.run_btn)
        btns.addWidget(self.cancel_btn)
        btns.addWidget(self.plots_btn)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addLayout(row)
        lay.addLayout(btns)
        lay.addWidget(self.bar)
        lay.addWidget(self.step_lbl)
        lay.addWidget(self.result_lbl)
        lay.addWidget(self.report_view)
        self.run_btn.clicked.connect(self.run_clicked)
        self.cancel_btn.clicked.connect(self.cancel_clicked)
        self.plots_btn.clicked.connect(self.save_plots_clicked)
        self.progress_event.connect(self._on_progress)
        self.runner: Any = None
        self.report: Any = None
        self.out_dir = default_out_dir("missions")  #: a folder per run: log, report, plots

    def run_clicked(self) -> None:
        """Validate the file, then fly it in a worker; progress arrives through a signal."""
        from cfindi.mission import load_mission

        try:
            mission = load_mission(self.path.text().strip())
        except (CfindiError, ValueError) as exc:
            self.ctx.bridge.report_error("mission", str(exc))
            self.result_lbl.setText("refused: " + str(exc).splitlines()[0])
            return
        self.run_mission(mission)

    def run_mission(self, mission: Any) -> None:
        """Fly a validated ``cfindi.mission.Mission`` in the selected mode (worker)."""
        from cfindi.mission.runner import MissionRunner

        if self.runner is not None and not self.run_btn.isEnabled():
            self.ctx.bridge.report_error("mission", "a mission is already running")
            return
        try:
            session = self.ctx.require_session()
            runner = MissionRunner(mission, vehicle=session.vehicle, mode=self.mode_box.currentData(),
                                   gains=self.ctx.extras.get("offboard_gains"),  # None: the mission's set
                                   out_dir=fresh_path(self.out_dir, "run"))
        except (CfindiError, ValueError) as exc:
            self.ctx.bridge.report_error("mission", str(exc))
            self.result_lbl.setText("refused: " + str(exc).splitlines()[0])
            return
        self.runner = runner
        session.mission = runner
        self.ctx.bridge.forward(runner.progress, self.progress_event.emit)
        self.report_view.clear()
        self.bar.setValue(0)
        self.result_lbl.setText(f"running {mission.name} ({runner.mission.mode}) …")
        self.run_btn.setEnabled(False)
        self.cancel_btn.setEnabled(True)
        self.ctx.tasks.run("mission", lambda p: runner.run(), on_done=self._done,
                           on_error=self._failed)

    def cancel_clicked(self) -> None:
        """Cancel the running mission (the runner lands the vehicle)."""
        if self.runner is not None:
            self.runner.cancel()
            self.ctx.bridge.log("mission cancel requested (landing)")

    def save_plots_clicked(self) -> list[str]:
        """Render the finished mission's report figures (must run on the UI thread)."""
        if self.runner is None:
            return []
        paths = self.runner.save_plots()
        self.ctx.bridge.log("mission plots: " + (", ".join(paths) or "none written"))
        return paths

    def _on_progress(self, ev: Any) -> None:
        if ev.n_steps > 0 and ev.step >= 0:
            frac = (ev.step + (1.0 if ev.kind == "done" else 0.0)) / ev.n_steps
            self.bar.setValue(int(round(100 * frac)))
        if ev.title:
            self.step_lbl.setText(f"step {ev.step + 1}/{ev.n_steps}: {ev.title} — {ev.kind}")
        self.ctx.bridge.log(f"mission [{ev.t:6.2f} s] {ev.kind}: {ev.title} {ev.text}".rstrip())
        if ev.kind == "failsafe":
            self.ctx.bridge.report_error("mission failsafe", ev.text)

    def _finish(self) -> None:
        self.run_btn.setEnabled(True)
        self.cancel_btn.setEnabled(False)
        session = self.ctx.session
        if session is not None:
            session.mission = None

    def _failed(self, message: str) -> None:
        self._finish()
        self.result_lbl.setText("error: " + message)

    def _done(self, report: Any) -> None:
        self._finish()
        self.report = report
        self.plots_btn.setEnabled(True)
        verdict = "PASS" if report.passed else "FAIL"
        self.result_lbl.setText(f"{verdict} — {report.mission} ({report.mode}): {report.status}"
                                + (f" ({report.reason})" if report.reason else "")
                                + (f"; log {report.log}" if report.log else ""))
        self.result_lbl.setStyleSheet("color: #007000" if report.passed else "color: #c00000")
        if report.passed:
            self.bar.setValue(100)
        for s in report.steps:
            top = QtWidgets.QTreeWidgetItem([f"{s.index + 1}. {s.title}", "yes" if s.passed else "NO",
                                             "", "", s.message])
            for r in s.results:
                top.addChild(QtWidgets.QTreeWidgetItem([r.criterion, "yes" if r.passed else "NO",
                                                        f"{r.value:.4g}", f"{r.limit:.4g}", r.detail]))
            self.report_view.addTopLevelItem(top)
        self.report_view.expandAll()
        if not report.passed:
            self.ctx.bridge.report_error("mission", f"{verdict}: {report.status} {report.reason}")
        self.finished.emit(report)
