"""Log recording panel: record chosen telemetry to the project's flight-log format.

A dedicated telemetry stream (``Session.vehicle.telemetry.subscribe``) feeds a
:class:`cfindi.logs.recorder.StreamRecorder`; the sidecar gets the vehicle (from
``cfindi.params.load_vehicle``), the firmware INDI parameter values in force and the block layout.
Disturbance injections from the disturbance panel are written as events.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from PySide6 import QtCore, QtWidgets

from cfindi.errors import CfindiError
from cfindi.fw import link_names as N
from cfindi.fw import names as fwn
from cfindi.ui.context import AppContext, default_out_dir, fresh_path

#: what identification and the disturbance analysis need, plus pose and motors
DEFAULT_VARS: tuple[str, ...] = (N.POS + N.RPY + N.GYRO + N.ACC_BODY + N.MOTOR
                                 + ("ctrlINDI.cmd_roll", "ctrlINDI.cmd_pitch", "ctrlINDI.cmd_yaw",
                                    "ctrlINDI.cmd_thrust", "posCtrlIndi.accRef_z",
                                    "posCtrlIndi.accFT_z", N.VBAT))


class RecordingPanel(QtWidgets.QWidget):
    """Start/stop a recording; shows rows written and the file."""

    started = QtCore.Signal(object)  #: StreamRecorder
    saved = QtCore.Signal(object)    #: Path of the finished log

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.ctx = ctx
        self.vars = QtWidgets.QPlainTextEdit(", ".join(DEFAULT_VARS))
        self.vars.setMaximumHeight(70)
        self.rate = QtWidgets.QDoubleSpinBox()
        self.rate.setRange(1.0, 100.0)
        self.rate.setValue(100.0)
        self.rate.setSuffix(" Hz")
        self.vehicle = QtWidgets.QLineEdit("cf21")
        self.vehicle.setToolTip("vehicle model for the sidecar (cfindi/params/data/vehicles.toml)")
        self.dir = QtWidgets.QLineEdit(str(default_out_dir("gui")))
        self.start_btn = QtWidgets.QPushButton("Start recording")
        self.stop_btn = QtWidgets.QPushButton("Stop")
        self.stop_btn.setEnabled(False)
        self.status = QtWidgets.QLabel("not recording")
        form = QtWidgets.QFormLayout(self)
        form.addRow("variables", self.vars)
        form.addRow("rate", self.rate)
        form.addRow("vehicle", self.vehicle)
        form.addRow("directory", self.dir)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.start_btn)
        row.addWidget(self.stop_btn)
        form.addRow(row)
        form.addRow(self.status)
        self.start_btn.clicked.connect(self.start_clicked)
        self.stop_btn.clicked.connect(self.stop_clicked)
        ctx.refresher.add_callback(self._tick)
        self._n = 0
        self.recorder: Any = None
        self.last_path: Path | None = None
        ctx.extras["recording_panel"] = self

    def names(self) -> list[str]:
        """Variables typed in the list (comma or newline separated)."""
        text = self.vars.toPlainText().replace("\n", ",")
        return [n.strip() for n in text.split(",") if n.strip()]

    def start_clicked(self) -> None:
        """Plan the stream, open the log, start writing (worker)."""
        from cfindi.logs.meta import LogMeta
        from cfindi.logs.recorder import StreamRecorder
        from cfindi.params import load_vehicle

        try:
            session = self.ctx.require_session()
            vp = load_vehicle(self.vehicle.text().strip())
        except CfindiError as exc:
            self.ctx.bridge.report_error("recording", str(exc))
            return
        toc = set(session.log_names())
        names = [n for n in self.names() if n in toc]
        missing = [n for n in self.names() if n not in toc]
        if missing:
            self.ctx.bridge.log("recording: not in the log TOC, skipped: " + ", ".join(missing))
        path = fresh_path(self.dir.text(), "gui", ".csv")
        rate = self.rate.value()
        self.start_btn.setEnabled(False)

        def work(progress: Any) -> Any:
            from cfindi.params.upload import show

            stream = session.vehicle.telemetry.subscribe(names, rate, name="recording")
            vehicle = {k: v for k, v in dataclasses.asdict(vp).items() if k != "sources"}
            meta = LogMeta(source=f"cfindi gui {session.uri}", vehicle=vehicle,
                           controller={"name": "firmware-indi", "stabilizer.controller":
                                       session.vehicle.params.cached(N.CONTROLLER)},
                           params={k: v for k, v in show(session.vehicle).items()},
                           rate_hz=rate, units={p.name: p.unit for p in fwn.INDI_LOGS})
            return StreamRecorder(path, stream, meta)

        self.ctx.tasks.run("recording", work, on_done=self._started,
                           on_error=lambda m: self.start_btn.setEnabled(True))

    def _started(self, recorder: Any) -> None:
        self.recorder = recorder
        self.ctx.extras["recording"] = recorder
        self.stop_btn.setEnabled(True)
        self.ctx.bridge.log(f"recording {len(recorder.stream.names)} variables to {recorder.path}")
        self.started.emit(recorder)

    def stop_clicked(self) -> None:
        """Finalise the log (worker) and stop its stream."""
        rec, self.recorder = self.recorder, None
        self.ctx.extras.pop("recording", None)
        self.stop_btn.setEnabled(False)
        if rec is None:
            return

        def work(progress: Any) -> Path:
            path = rec.close()
            rec.stream.stop()
            return path

        def done(path: Path) -> None:
            self.last_path = path
            self.start_btn.setEnabled(True)
            self.status.setText(f"saved {rec.rows} rows to {path}")
            self.ctx.bridge.log(f"recording saved: {path} ({rec.rows} rows)")
            if rec.errors:
                self.ctx.bridge.report_error("recording", f"{len(rec.errors)} write error(s): "
                                             + rec.errors[0])
            self.saved.emit(path)

        self.ctx.tasks.run("recording-stop", work, on_done=done)

    def _tick(self) -> None:
        self._n += 1
        rec = self.recorder
        if rec is not None and self._n % 10 == 0:
            self.status.setText(f"recording: {rec.rows} rows -> {rec.path}")

    def shutdown(self) -> None:
        """Finalise a running recording when the window closes (nothing is lost)."""
        if self.recorder is not None:
            self.recorder.close()
            self.recorder = None
