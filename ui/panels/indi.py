"""INDI parameter panel: onboard ``ctrlINDI.*`` / ``posCtrlIndi.*`` (read, edit, validate, upload
with read-back, persist, load/save a parameter file) and the offboard outer-loop gain editor
(:mod:`cfindi.ui.panels.offboard_gains`).

Binds to ``cfindi.params`` (``ParamSet``, ``validate``, ``upload`` in firmware order with
``stabilizer.controller = 3`` last, ``show``, ``load_param_set``), ``cfindi.ident.paramfile``
(writing). Names, units and defaults come from
``cfindi.fw.names``. Nothing is validated or uploaded by code in this file.
"""
from __future__ import annotations

from typing import Any

from PySide6 import QtCore, QtGui, QtWidgets

from cfindi.errors import CfindiError
from cfindi.fw import names as fwn
from cfindi.params.indi_set import ParamSet, load_param_set, validate
from cfindi.ui.context import AppContext

COL_NAME, COL_UNIT, COL_DEFAULT, COL_VEHICLE, COL_NEW, COL_STATUS = range(6)
OK_BG = QtGui.QColor("#d8f5d8")
BAD_BG = QtGui.QColor("#f8d0d0")
EDIT_BG = QtGui.QColor("#fff3c4")


class IndiPanel(QtWidgets.QWidget):
    """Table of every firmware INDI parameter with its vehicle value and an editable new value."""

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.ctx = ctx
        self.params = list(fwn.INDI_PARAMS)
        self.table = QtWidgets.QTableWidget(len(self.params), 6)
        self.table.setHorizontalHeaderLabels(["parameter", "unit", "fw default", "on vehicle",
                                              "new value", "status"])
        self.table.verticalHeader().setVisible(False)
        for r, p in enumerate(self.params):
            for c, text in ((COL_NAME, p.name), (COL_UNIT, p.unit), (COL_DEFAULT, f"{p.default:g}"),
                            (COL_VEHICLE, ""), (COL_STATUS, "")):
                item = QtWidgets.QTableWidgetItem(text)
                item.setFlags(item.flags() & ~QtCore.Qt.ItemFlag.ItemIsEditable)
                if c == COL_NAME:
                    item.setToolTip(f"{p.doc}\nsource: {p.source}")
                self.table.setItem(r, c, item)
            self.table.setItem(r, COL_NEW, QtWidgets.QTableWidgetItem(""))
        self.table.resizeColumnsToContents()
        self.table.itemChanged.connect(self._item_changed)
        self.read_btn = QtWidgets.QPushButton("Read from vehicle")
        self.defaults_btn = QtWidgets.QPushButton("Firmware defaults")
        self.load_btn = QtWidgets.QPushButton("Load file…")
        self.save_btn = QtWidgets.QPushButton("Save file…")
        self.validate_btn = QtWidgets.QPushButton("Validate")
        self.upload_btn = QtWidgets.QPushButton("Upload (read back)")
        self.persist = QtWidgets.QCheckBox("persist where the firmware allows")
        self.message = QtWidgets.QPlainTextEdit()
        self.message.setReadOnly(True)
        self.message.setMaximumHeight(110)
        from cfindi.ui.panels.offboard_gains import OffboardGainsEditor

        self.offboard = OffboardGainsEditor(ctx)  #: per-gain offboard editor (ctx.extras)

        buttons = QtWidgets.QGridLayout()
        for i, b in enumerate((self.read_btn, self.defaults_btn, self.load_btn, self.save_btn,
                               self.validate_btn, self.upload_btn)):
            buttons.addWidget(b, i // 3, i % 3)
        onboard = QtWidgets.QWidget()
        ob = QtWidgets.QVBoxLayout(onboard)
        ob.addWidget(self.table, 1)
        ob.addLayout(buttons)
        ob.addWidget(self.persist)
        ob.addWidget(self.message)
        self.tabs = QtWidgets.QTabWidget()
        self.tabs.addTab(onboard, "Onboard (ctrlINDI.*, posCtrlIndi.*)")
        self.tabs.addTab(self.offboard, "Offboard gains (host)")
        lay = QtWidgets.QVBoxLayout(self)
        lay.addWidget(self.tabs)

        self.read_btn.clicked.connect(self.read_clicked)
        self.defaults_btn.clicked.connect(self.fill_defaults)
        self.load_btn.clicked.connect(self._load_dialog)
        self.save_btn.clicked.connect(self._save_dialog)
        self.validate_btn.clicked.connect(lambda: self.validate_clicked())
        self.upload_btn.clicked.connect(self.upload_clicked)
        self.last_report: Any = None
        ctx.extras["indi_panel"] = self

    # ---- table helpers ------------------------------------------------------------------------
    def row_of(self, name: str) -> int:
        """Row index of a parameter name (KeyError if not an INDI parameter)."""
        for r, p in enumerate(self.params):
            if p.name == name:
                return r
        raise KeyError(name)

    def set_new_value(self, name: str, value: float | int | str) -> None:
        """Put ``value`` in the "new value" cell of ``name`` (as a user would type it)."""
        self.table.item(self.row_of(name), COL_NEW).setText(f"{value:.9g}" if isinstance(
            value, float) else str(value))

    def vehicle_value(self, name: str) -> str:
        """Text of the "on vehicle" cell."""
        return self.table.item(self.row_of(name), COL_VEHICLE).text()

    def status_of(self, name: str) -> str:
        """Text of the status cell."""
        return self.table.item(self.row_of(name), COL_STATUS).text()

    def edited_values(self) -> dict[str, str]:
        """Non-empty "new value" cells: name -> text as typed."""
        out = {}
        for r, p in enumerate(self.params):
            text = self.table.item(r, COL_NEW).text().strip()
            if text:
                out[p.name] = text
        return out

    def _item_changed(self, item: QtWidgets.QTableWidgetItem) -> None:
        if item.column() == COL_NEW:
            item.setBackground(EDIT_BG if item.text().strip() else QtGui.QColor("white"))

    def _set_status(self, name: str, text: str, ok: bool | None) -> None:
        it = self.table.item(self.row_of(name), COL_STATUS)
        it.setText(text)
        it.setBackground(OK_BG if ok else BAD_BG if ok is False else QtGui.QColor("white"))

    def _say(self, text: str) -> None:
        self.message.appendPlainText(text)

    def _param_set(self) -> ParamSet:
        """The edited values as a ``ParamSet`` (text parsed as numbers; bad text -> ConfigError)."""
        from cfindi.errors import ConfigError

        vals: dict[str, float | int] = {}
        bad = []
        for name, text in self.edited_values().items():
            try:
                v = float(text)
            except ValueError:
                bad.append(f"{name}: {text!r} is not a number")
                continue
            vals[name] = int(v) if fwn.PARAM_BY_NAME[name].ctype != "float" and v.is_integer() else v
        if bad:
            raise ConfigError("parameter set refused, nothing sent:\n  " + "\n  ".join(bad))
        return ParamSet(vals, "GUI table")

    # ---- actions --------------------------------------------------------------------------------
    def fill_defaults(self) -> None:
        """Fill "new value" with the firmware defaults."""
        for p in self.params:
            self.set_new_value(p.name, p.default)

    def read_clicked(self) -> None:
        """Fresh read of every INDI parameter from the vehicle (worker)."""
        try:
            session = self.ctx.require_session()
        except CfindiError as exc:
            self.ctx.bridge.report_error("INDI read", str(exc))
            return
        from cfindi.params.upload import show

        self.ctx.tasks.run("INDI read", lambda p: show(session.vehicle), on_done=self._show_values)

    def _show_values(self, values: dict[str, float | int]) -> None:
        for name, v in values.items():
            try:
                r = self.row_of(name)
            except KeyError:
                continue
            self.table.item(r, COL_VEHICLE).setText(f"{v:.7g}")
        self._say(f"read {len(values)} values from the vehicle")

    def validate_clicked(self, quiet: bool = False) -> dict[str, float | int] | None:
        """Validate the edited values (against the vehicle's TOC when connected); show problems."""
        for name in self.edited_values():
            self._set_status(name, "", None)
        try:
            toc = self.ctx.session.vehicle.params.toc() if self.ctx.session is not None else None
            values = validate(self._param_set(), toc)
        except CfindiError as exc:
            self._say(str(exc))
            for name in self.edited_values():
                if name in str(exc):
                    self._set_status(name, "refused", False)
            self.ctx.bridge.report_error("INDI validate", str(exc).splitlines()[0])
            return None
        for name in values:
            if name in self.edited_values():
                self._set_status(name, "valid", True)
        if not quiet:
            self._say(f"{len(values)} value(s) valid" + ("" if toc is not None else
                                                         " (checked offline: not connected)"))
        return values

    def upload_clicked(self) -> None:
        """Validate, then upload in firmware order with read-back (worker, progress shown)."""
        try:
            session = self.ctx.require_session()
        except CfindiError as exc:
            self.ctx.bridge.report_error("INDI upload", str(exc))
            return
        if self.validate_clicked(quiet=True) is None:
            return
        pset = self._param_set()
        persist = self.persist.isChecked()
        from cfindi.params.upload import upload

        self.upload_btn.setEnabled(False)
        n = len(pset) + 1

        def work(progress: Any) -> Any:
            done = [0]

            def say(text: str) -> None:
                done[0] += 1
                progress(min(done[0] / n, 1.0), text)
                self.ctx.bridge.log("param " + text)

            return upload(session.vehicle, pset, persist=persist, progress=say)

        self.ctx.tasks.run("INDI upload", work, on_done=self._uploaded,
                           on_error=lambda m: (self.upload_btn.setEnabled(True), self._say(m)))

    def _uploaded(self, report: Any) -> None:
        self.upload_btn.setEnabled(True)
        self.last_report = report
        for name, old, new, back in report.written:
            try:
                r = self.row_of(name)
            except KeyError:
                continue
            self.table.item(r, COL_VEHICLE).setText(f"{back:.7g}")
            self._set_status(name, f"read back {back:.7g}", True)
        self._say(f"uploaded {len(report.written)} value(s), every one read back"
                  + ("; controller re-initialised" if report.reinitialised else ""))
        if report.not_persistent:
            self._say(f"not persistent on this firmware (volatile): {len(report.not_persistent)} "
                      "value(s) — re-upload after a reboot")

    # ---- files ------------------------------------------------------------------------------------
    def load_file(self, path: str) -> None:
        """Fill "new value" from a parameter TOML (identification output or a set file)."""
        try:
            pset = load_param_set(path)
        except CfindiError as exc:
            self.ctx.bridge.report_error("INDI load", str(exc))
            return
        unknown = []
        for name, v in pset.values.items():
            try:
                self.set_new_value(name, v)
            except KeyError:
                unknown.append(name)
        self._say(f"loaded {len(pset) - len(unknown)} value(s) from {path}"
                  + (f"; not INDI parameters, ignored: {', '.join(unknown)}" if unknown else ""))

    def save_file(self, path: str) -> None:
        """Write the edited values as a parameter TOML (``cfindi.ident.paramfile`` layout)."""
        from cfindi.ident.paramfile import write_params

        values = self.validate_clicked(quiet=True)
        if values is None:
            return
        try:
            write_params(path, values, source="cfindi gui", merge=False)
        except CfindiError as exc:
            self.ctx.bridge.report_error("INDI save", str(exc))
            return
        self._say(f"saved {len(values)} value(s) to {path}")

    def _load_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getOpenFileName(self, "INDI parameter file", "",
                                                        "TOML (*.toml);;all (*)")
        if path:
            self.load_file(path)

    def _save_dialog(self) -> None:
        path, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Save INDI parameters", "indi.toml",
                                                        "TOML (*.toml)")
        if path:
            self.save_file(path)
