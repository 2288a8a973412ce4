"""Parameters and log blocks (cfclient's Parameters and Log-blocks tabs).

Parameters: every parameter of the vehicle's TOC, grouped, with type, access and the value cflib
holds; double-click a value to edit it: written with ``ParamClient.set`` (typed against the TOC,
read back) in a worker. Log blocks: the link's telemetry streams (``Telemetry.streams``) with
their planned blocks and the link budget (``cfindi.link.link_budget``).
"""
from __future__ import annotations

from typing import Any

from PySide6 import QtCore, QtWidgets

from cfindi.errors import CfindiError
from cfindi.ui.context import AppContext


class ParamsPanel(QtWidgets.QWidget):
    """All parameters (tree) and the active log blocks."""

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.ctx = ctx
        self.filter = QtWidgets.QLineEdit()
        self.filter.setPlaceholderText("filter, e.g. stabilizer")
        self.refresh_btn = QtWidgets.QPushButton("Refresh")
        self.tree = QtWidgets.QTreeWidget()
        self.tree.setHeaderLabels(["parameter", "type", "access", "value"])
        self.tree.itemDoubleClicked.connect(self._edit)
        self.tree.itemChanged.connect(self._changed)
        self.blocks = QtWidgets.QTreeWidget()
        self.blocks.setHeaderLabels(["stream / block", "period", "bytes", "variables"])
        self.budget = QtWidgets.QLabel("")
        self.budget.setWordWrap(True)
        row = QtWidgets.QHBoxLayout()
        row.addWidget(self.filter, 1)
        row.addWidget(self.refresh_btn)
        split = QtWidgets.QSplitter(QtCore.Qt.Orientation.Vertical)
        split.addWidget(self.tree)
        box = QtWidgets.QWidget()
        bl = QtWidgets.QVBoxLayout(box)
        bl.setContentsMargins(0, 0, 0, 0)
        bl.addWidget(QtWidgets.QLabel("Log blocks"))
        bl.addWidget(self.blocks)
        bl.addWidget(self.budget)
        split.addWidget(box)
        lay = QtWidgets.QVBoxLayout(self)
        lay.addLayout(row)
        lay.addWidget(split, 1)
        self.refresh_btn.clicked.connect(self.refresh)
        self.filter.textChanged.connect(self._apply_filter)
        self._items: dict[str, QtWidgets.QTreeWidgetItem] = {}
        self._filling = False

    def refresh(self) -> None:
        """Rebuild both views from the connected vehicle (cached values: no link traffic)."""
        session = self.ctx.session
        self.tree.clear()
        self.blocks.clear()
        self._items.clear()
        if session is None:
            self.ctx.bridge.report_error("parameters", "not connected")
            return
        p = session.vehicle.params
        self._filling = True
        groups: dict[str, QtWidgets.QTreeWidgetItem] = {}
        for name, info in sorted(p.toc().items()):
            g, n = name.split(".", 1)
            top = groups.get(g)
            if top is None:
                top = groups[g] = QtWidgets.QTreeWidgetItem([g])
                self.tree.addTopLevelItem(top)
            try:
                value = f"{p.cached(name):.7g}"
            except CfindiError:
                value = "?"
            it = QtWidgets.QTreeWidgetItem([n, info.ctype, "RO" if info.readonly else
                                            ("RW persistent" if info.persistent else "RW"), value])
            it.setData(0, QtCore.Qt.ItemDataRole.UserRole, name)
            top.addChild(it)
            self._items[name] = it
        self._filling = False
        self._apply_filter(self.filter.text())
        self._fill_blocks(session)

    def _fill_blocks(self, session: Any) -> None:
        from cfindi.link import link_budget
        from cfindi.link.backend import budget_kind

        streams = session.vehicle.telemetry.streams()
        for s in streams:
            top = QtWidgets.QTreeWidgetItem([s.name, "", "", ", ".join(s.names)])
            for b in s.plan.blocks:
                top.addChild(QtWidgets.QTreeWidgetItem([b.name, f"{b.period_ms} ms", str(b.nbytes),
                                                        ", ".join(v for v, _ in b.variables)]))
            self.blocks.addTopLevelItem(top)
        self.blocks.expandAll()
        rate = 1.0 / session.vehicle.streamer.period if session.vehicle.streamer else 0.0
        self.budget.setText(link_budget([s.plan for s in streams], setpoint_rate_hz=rate,
                                        kind=budget_kind(session.uri)).summary())

    def _apply_filter(self, text: str) -> None:
        text = text.strip().lower()
        for i in range(self.tree.topLevelItemCount()):
            top = self.tree.topLevelItem(i)
            visible = 0
            for j in range(top.childCount()):
                ch = top.child(j)
                show = not text or text in ch.data(0, QtCore.Qt.ItemDataRole.UserRole).lower()
                ch.setHidden(not show)
                visible += show
            top.setHidden(visible == 0)
            top.setExpanded(bool(text) and visible > 0)

    def _edit(self, item: QtWidgets.QTreeWidgetItem, column: int) -> None:
        if item.data(0, QtCore.Qt.ItemDataRole.UserRole) and item.text(2) != "RO":
            item.setFlags(item.flags() | QtCore.Qt.ItemFlag.ItemIsEditable)
            self.tree.editItem(item, 3)

    def _changed(self, item: QtWidgets.QTreeWidgetItem, column: int) -> None:
        name = item.data(0, QtCore.Qt.ItemDataRole.UserRole)
        if self._filling or column != 3 or not name:
            return
        self.set_value(name, item.text(3))

    def set_value(self, name: str, text: str) -> None:
        """Write ``text`` (a number) to ``name`` with read-back; the cell shows the read-back."""
        session = self.ctx.session
        if session is None:
            self.ctx.bridge.report_error("parameters", "not connected")
            return
        try:
            value = float(text)
        except ValueError:
            self.ctx.bridge.report_error("parameters", f"{name}: {text!r} is not a number")
            return
        item = self._items.get(name)

        def done(back: float) -> None:
            if item is not None:
                self._filling = True
                item.setText(3, f"{back:.7g}")
                self._filling = False
            self.ctx.bridge.log(f"param {name} = {back!r} (read back)")

        def failed(msg: str) -> None:
            if item is not None:
                try:
                    old = session.vehicle.params.cached(name)
                except CfindiError:
                    return
                self._filling = True
                item.setText(3, f"{old:.7g}")
                self._filling = False

        self.ctx.tasks.run(f"param {name}", lambda p: session.vehicle.params.set(name, value),
                           on_done=done, on_error=failed)
