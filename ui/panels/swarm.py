"""Swarm panel: fly a swarm mission (``[[vehicles]]``) and watch every vehicle.

Binds to ``cfindi.swarm`` only: ``load_swarm_mission`` (validated before anything is sent),
``SwarmRunner(swarm, uris=..., out_dir=...)`` run in a worker, its ``progress`` signal
(forwarded through the bridge to the console), ``cfindi.swarm.live.StatusBoard.snapshot()``
polled on a timer for the top view (every vehicle with its trail, coloured by state) and the
status table, and the runner's commands: *Land all* (``cancel``), *EMERGENCY STOP ALL*
(``emergency_stop()``), and for the selected rows *Land selected* (``land(name)``) and
*E-stop selected* (``emergency_stop(name)``). The swarm connects its own links (the file's
URIs, or the ones typed here): it does not use the connect bar's session.
"""
from __future__ import annotations

import time
from typing import Any

from PySide6 import QtCore, QtWidgets

from cfindi import frames
from cfindi.errors import CfindiError
from cfindi.ui.context import AppContext, default_out_dir, fresh_path
from cfindi.ui.widgets.browse_button import browse_button
from cfindi.ui.widgets.swarm_view import SwarmView

COLUMNS = ("vehicle", "state", "failsafe mode", "step", "x [m]", "y [m]", "z [m]", "last event")


class SwarmPanel(QtWidgets.QWidget):
    """Run a swarm mission file; live top view, per-vehicle status and commands."""

    finished = QtCore.Signal(object)  #: SwarmReport
    swarm_text = QtCore.Signal(str, object)  #: (vehicle or "swarm", progress) on the UI thread

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None,
                 refresh_hz: float = 10.0) -> None:
        super().__init__(parent)
        self.ctx = ctx
        self.path = QtWidgets.QLineEdit()
        self.path.setPlaceholderText("swarm mission TOML, e.g. missions/swarm/pair.toml")
        browse = browse_button(self, "…", self.path, "Swarm mission", "missions/swarm",
                               "TOML (*.toml)")
        self.uris = QtWidgets.QLineEdit()
        self.uris.setPlaceholderText("URIs in vehicle order, comma separated (empty: the file's)")
        self.run_btn = QtWidgets.QPushButton("Run swarm")
        self.land_all_btn = QtWidgets.QPushButton("Land all")
        self.estop_all_btn = QtWidgets.QPushButton("EMERGENCY STOP ALL")
        self.estop_all_btn.setStyleSheet("background: #c00000; color: white; font-weight: bold")
        self.land_one_btn = QtWidgets.QPushButton("Land selected")
        self.estop_one_btn = QtWidgets.QPushButton("E-stop selected")
        for b in (self.land_all_btn, self.land_one_btn, self.estop_one_btn):
            b.setEnabled(False)
        self.view = SwarmView()
        self.table = QtWidgets.QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setEditTriggers(QtWidgets.QAbstractItemView.EditTrigger.NoEditTriggers)
        self.table.horizontalHeader().setStretchLastSection(True)
        self.result_lbl = QtWidgets.QLabel("")
        self.result_lbl.setWordWrap(True)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.path, 1)
        row.addWidget(browse)
        btns = QtWidgets.QHBoxLayout()
        for b in (self.run_btn, self.land_all_btn, self.estop_all_btn, self.land_one_btn,
                  self.estop_one_btn):
            btns.addWidget(b)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addLayout(row)
        lay.addWidget(self.uris)
        lay.addLayout(btns)
        lay.addWidget(self.view, 3)
        lay.addWidget(self.table, 2)
        lay.addWidget(self.result_lbl)
        self.run_btn.clicked.connect(self.run_clicked)
        self.land_all_btn.clicked.connect(self.land_all)
        self.estop_all_btn.clicked.connect(self.emergency_stop_all)
        self.land_one_btn.clicked.connect(lambda: self._selected(lambda r, n: r.land(n), "land"))
        self.estop_one_btn.clicked.connect(
            lambda: self._selected(lambda r, n: r.emergency_stop(n), "EMERGENCY STOP"))
        self.swarm_text.connect(self._on_progress)
        self.runner: Any = None
        self.board: Any = None
        self.report: Any = None
        self.out_dir = default_out_dir("swarm")  #: a folder per run: logs, reports
        self._t0 = time.monotonic()
        self.timer = QtCore.QTimer(self)
        self.timer.setInterval(int(1000 / refresh_hz))
        self.timer.timeout.connect(self.refresh)

    # -- starting -----------------------------------------------------------------------------
    def run_clicked(self) -> None:
        """Validate the file (refused before anything is sent), then fly it in a worker."""
        from cfindi.swarm import load_swarm_mission

        try:
            swarm = load_swarm_mission(self.path.text().strip())
        except (CfindiError, ValueError) as exc:
            self._refused(exc)
            return
        uris = [u.strip() for u in self.uris.text().split(",") if u.strip()] or None
        self.run_swarm(swarm, uris=uris)

    def run_swarm(self, swarm: Any, uris: list[str] | None = None) -> bool:
        """Fly a validated ``cfindi.swarm.SwarmMission`` (``uris`` replaces the file's)."""
        from cfindi.swarm import SwarmRunner
        from cfindi.swarm.live import StatusBoard

        if self.ctx.tasks.running("swarm"):
            self.ctx.bridge.report_error("swarm", "a swarm mission is already running")
            return False
        try:
            runner = SwarmRunner(swarm, uris=uris, out_dir=fresh_path(self.out_dir, swarm.name))
        except (CfindiError, ValueError) as exc:
            self._refused(exc)
            return False
        self.runner, self.board, self.report = runner, StatusBoard(runner), None
        self.ctx.bridge.forward(runner.progress, self.swarm_text.emit)
        self.view.clear()
        self.table.setRowCount(len(swarm.vehicles))
        self._t0 = time.monotonic()
        self.result_lbl.setStyleSheet("")
        self.result_lbl.setText(f"running {swarm.name} with {len(swarm.vehicles)} vehicles …")
        self._set_running(True)
        self.timer.start()
        self.ctx.tasks.run("swarm", lambda p: runner.run(), on_done=self._done,
                           on_error=self._failed)
        return True

    # -- commands (UI thread; the runner's methods never block) ------------------------------
    def land_all(self) -> None:
        if self.runner is not None:
            self.runner.cancel()
            self.ctx.bridge.log("swarm: land all requested")

    def emergency_stop_all(self) -> None:
        if self.runner is not None:
            self.runner.emergency_stop()
            self.ctx.bridge.log("swarm: EMERGENCY STOP ALL")

    def _selected(self, act, what: str) -> list[str]:
        rows = [i.row() for i in self.table.selectionModel().selectedRows()]
        names = [self.table.item(r, 0).text() for r in rows if self.table.item(r, 0) is not None]
        if self.runner is not None:
            for n in names:
                act(self.runner, n)
                self.ctx.bridge.log(f"swarm: {what} {n}")
        return names

    def select(self, names: list[str]) -> None:
        """Select the rows of ``names`` (the per-vehicle buttons act on the selection)."""
        self.table.clearSelection()
        mode = QtCore.QItemSelectionModel.SelectionFlag
        for i in range(self.table.rowCount()):
            item = self.table.item(i, 0)
            if item is not None and item.text() in names:
                self.table.selectionModel().select(self.table.model().index(i, 0),
                                                   mode.Select | mode.Rows)

    # -- display ------------------------------------------------------------------------------
    def refresh(self) -> None:
        """Timer: the board's snapshot into the top view and the table."""
        if self.board is None:
            return
        t = time.monotonic() - self._t0
        for i, s in enumerate(self.board.snapshot()):
            xyz = None if s.pos_ned is None else frames.ned_to_enu(s.pos_ned)
            self.view.set_vehicle(s.name, t, None if xyz is None else float(xyz[0]),
                                  None if xyz is None else float(xyz[1]), s.phase)
            cells = [s.name, s.phase, s.mode, s.step] + (
                ["", "", ""] if xyz is None else [f"{float(v):.2f}" for v in xyz]) + [s.text]
            for j, text in enumerate(cells):
                item = self.table.item(i, j)
                if item is None:
                    self.table.setItem(i, j, QtWidgets.QTableWidgetItem(text))
                elif item.text() != text:
                    item.setText(text)

    def _on_progress(self, name: str, p: Any) -> None:
        text = p if isinstance(p, str) else f"[{p.t:6.2f} s] {p.kind}: {p.title} {p.text}".rstrip()
        self.ctx.bridge.log(f"swarm {name}: {text}")
        if not isinstance(p, str) and p.kind == "failsafe":
            self.ctx.bridge.report_error(f"swarm {name} failsafe", p.text)

    def _set_running(self, on: bool) -> None:
        self.run_btn.setEnabled(not on)
        for b in (self.land_all_btn, self.land_one_btn, self.estop_one_btn):
            b.setEnabled(on)

    def _refused(self, exc: Exception) -> None:
        self.ctx.bridge.report_error("swarm", str(exc))
        self.result_lbl.setText("refused: " + str(exc).splitlines()[0])

    def _failed(self, message: str) -> None:
        self._set_running(False)
        self.timer.stop()
        self.result_lbl.setText("error: " + message)

    def _done(self, report: Any) -> None:
        self.refresh()
        self.timer.stop()
        self._set_running(False)
        self.report = report
        verdict = "PASS" if report.passed else "FAIL"
        self.result_lbl.setText(f"{verdict} — {report.mission}: {report.status}"
                                + (f" ({report.reason})" if report.reason else ""))
        self.result_lbl.setStyleSheet("color: #007000" if report.passed else "color: #c00000")
        self.finished.emit(report)
