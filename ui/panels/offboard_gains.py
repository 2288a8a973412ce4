"""Offboard outer-loop gain editor (inside the INDI panel): pick a gain set, edit any of its
outer-loop gains, apply the checked result to the next offboard flight or mission started from
the GUI.

Binds to ``cfindi.control.gains``: ``gain_set_names``/``load_gains`` (the sets),
``OUTER_GAIN_RANGES`` (every editable gain, its unit and safe range), ``edit_outer_gains``
(parse + validate: finite, in range, damping rule — refusals come back as ConfigError and are
shown), ``describe_outer_gains``. The applied set (a name or a ``ThesisGains``) is put in
``ctx.extras["offboard_gains"]``, where the flight panel and the mission box take it from.
Nothing is validated by code in this file.
"""
from __future__ import annotations

from typing import Any

from PySide6 import QtCore, QtGui, QtWidgets

from cfindi.control.gains import (OUTER_GAIN_RANGES, describe_outer_gains, edit_outer_gains,
                                  gain_set_names, load_gains, outer_gain_values)
from cfindi.errors import CfindiError
from cfindi.ui.context import AppContext

DEFAULT_SET = "firmware_like"  #: as `cfindi fly` (met every demo criterion offboard)
COL_KEY, COL_UNIT, COL_RANGE, COL_SET, COL_NEW, COL_STATUS = range(6)
OK_BG, BAD_BG = QtGui.QColor("#d8f5d8"), QtGui.QColor("#f8d0d0")


class OffboardGainsEditor(QtWidgets.QGroupBox):
    """Gain-set picker + one row per outer-loop gain (editable "new value")."""

    applied = QtCore.Signal(object)  #: the gains now in force for the next flight (name or object)

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__("Offboard INDI outer-loop gains (host loop; cfindi.control.gains)", parent)
        self.ctx = ctx
        self.gain_set = QtWidgets.QComboBox()
        self.gain_set.addItems(gain_set_names())
        self.table = QtWidgets.QTableWidget(len(OUTER_GAIN_RANGES), 6)
        self.table.setHorizontalHeaderLabels(["gain", "unit", "safe range", "in set", "new value",
                                              "status"])
        self.table.verticalHeader().setVisible(False)
        for r, rng in enumerate(OUTER_GAIN_RANGES):
            for c, text in ((COL_KEY, rng.key), (COL_UNIT, rng.unit),
                            (COL_RANGE, f"{rng.lo:g} … {rng.hi:g}"), (COL_SET, ""), (COL_STATUS, "")):
                item = QtWidgets.QTableWidgetItem(text)
                item.setFlags(item.flags() & ~QtCore.Qt.ItemFlag.ItemIsEditable)
                if c in (COL_KEY, COL_RANGE):
                    item.setToolTip(rng.source)
                self.table.setItem(r, c, item)
            self.table.setItem(r, COL_NEW, QtWidgets.QTableWidgetItem(""))
        self.table.resizeColumnsToContents()
        self.table.setMinimumHeight(200)
        self.apply_btn = QtWidgets.QPushButton("Apply to the next offboard flight")
        self.reset_btn = QtWidgets.QPushButton("Reset to the set")
        self.in_force = QtWidgets.QLabel("")
        self.in_force.setWordWrap(True)
        self.in_force.setObjectName("offboardGainsInForce")
        form = QtWidgets.QFormLayout()
        form.addRow("gain set", self.gain_set)
        btns = QtWidgets.QHBoxLayout()
        btns.addWidget(self.apply_btn)
        btns.addWidget(self.reset_btn)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addLayout(form)
        lay.addWidget(self.table)
        lay.addLayout(btns)
        lay.addWidget(self.in_force)
        self.gain_set.currentTextChanged.connect(self.select_set)
        self.apply_btn.clicked.connect(self.apply_clicked)
        self.reset_btn.clicked.connect(lambda: self.select_set(self.gain_set.currentText()))
        self.base: Any = None
        if self.gain_set.findText(DEFAULT_SET) >= 0:
            self.gain_set.setCurrentText(DEFAULT_SET)
        self.select_set(self.gain_set.currentText())

    # ---- helpers ----------------------------------------------------------------------------
    def row_of(self, key: str) -> int:
        """Row of an editor key (``k_xi.n``, ``max_tilt``, ...); KeyError if unknown."""
        for r, rng in enumerate(OUTER_GAIN_RANGES):
            if rng.key == key:
                return r
        raise KeyError(key)

    def set_new_value(self, key: str, text: str) -> None:
        """Type ``text`` into the "new value" cell of ``key`` (as a user would)."""
        self.table.item(self.row_of(key), COL_NEW).setText(str(text))

    def edits(self) -> dict[str, str]:
        """Non-empty "new value" cells: key -> text as typed."""
        out = {}
        for r, rng in enumerate(OUTER_GAIN_RANGES):
            text = self.table.item(r, COL_NEW).text().strip()
            if text:
                out[rng.key] = text
        return out

    def status_of(self, key: str) -> str:
        return self.table.item(self.row_of(key), COL_STATUS).text()

    def _status(self, key: str, text: str, ok: bool | None) -> None:
        it = self.table.item(self.row_of(key), COL_STATUS)
        it.setText(text)
        it.setBackground(OK_BG if ok else BAD_BG if ok is False else QtGui.QColor("white"))

    def _put(self, gains: Any) -> None:
        """Make ``gains`` (a set name or a ThesisGains) the one the next flight uses."""
        self.ctx.extras["offboard_gains"] = gains
        g = load_gains(gains) if isinstance(gains, str) else gains
        self.in_force.setText("next offboard flight: " + describe_outer_gains(g))
        self.applied.emit(gains)

    # ---- actions ----------------------------------------------------------------------------
    def select_set(self, name: str) -> None:
        """Show set ``name``, clear the edits, and use the set as it is."""
        try:
            self.base = load_gains(name)
        except CfindiError as exc:
            self.ctx.bridge.report_error("offboard gains", str(exc))
            return
        for key, v in outer_gain_values(self.base).items():
            r = self.row_of(key)
            self.table.item(r, COL_SET).setText(f"{v:.6g}")
            self.table.item(r, COL_NEW).setText("")
            self._status(key, "", None)
        self._put(name)

    def apply_clicked(self) -> Any:
        """Validate the edits against the safe ranges; apply them, or refuse and show why."""
        edits = self.edits()
        for key in edits:
            self._status(key, "", None)
        try:
            g = edit_outer_gains(self.base, edits)
        except CfindiError as exc:
            for key in edits:
                refused = any(line.strip().startswith((key + " ", repr(key))) or f" {key} " in line
                              for line in str(exc).splitlines()[1:])
                self._status(key, "refused" if refused else "", False if refused else None)
            self.ctx.bridge.report_error("offboard gains", str(exc))
            self.in_force.setText("REFUSED (still in force: previous gains): "
                                  + str(exc).splitlines()[1].strip())
            return None
        for key in edits:
            self._status(key, "applied", True)
        self._put(g if edits else self.base.name)
        return g
