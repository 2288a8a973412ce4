"""Live plots panel: several scrolling plots of any TOC variable, shared time window and pause."""
from __future__ import annotations

from collections.abc import Callable, Sequence

from PySide6 import QtCore, QtWidgets

from cfindi.ui.viewmodels import TelemetryStore
from cfindi.ui.widgets.scrolling_plot import PlotRefresher, ScrollingPlot


class PlotsPanel(QtWidgets.QWidget):
    """A stack of :class:`ScrollingPlot` with add/remove plot, time window [s] and pause."""

    subscribe_requested = QtCore.Signal(str)  #: a variable was added to a plot (link must log it)

    def __init__(self, store: TelemetryStore, refresher: PlotRefresher, *,
                 names_provider: Callable[[], Sequence[str]] | None = None,
                 parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self._store = store
        self._refresher = refresher
        self._names = names_provider or store.names
        self.plots: list[ScrollingPlot] = []
        self.window = QtWidgets.QDoubleSpinBox()
        self.window.setRange(0.5, 60.0)
        self.window.setValue(10.0)
        self.window.setSuffix(" s")
        self.window.setToolTip("visible time window")
        self.window.valueChanged.connect(self._set_window)
        self.pause = QtWidgets.QCheckBox("Pause")
        self.pause.toggled.connect(self._set_paused)
        add = QtWidgets.QPushButton("Add plot")
        add.clicked.connect(lambda: self.add_plot())
        remove = QtWidgets.QPushButton("Remove last plot")
        remove.clicked.connect(self.remove_last_plot)
        bar = QtWidgets.QHBoxLayout()
        bar.addWidget(QtWidgets.QLabel("Window"))
        bar.addWidget(self.window)
        bar.addWidget(self.pause)
        bar.addStretch(1)
        bar.addWidget(add)
        bar.addWidget(remove)
        self.splitter = QtWidgets.QSplitter(QtCore.Qt.Orientation.Vertical)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(2, 2, 2, 2)
        lay.addLayout(bar)
        lay.addWidget(self.splitter, 1)

    def add_plot(self, channels: Sequence[str] = (), title: str = "") -> ScrollingPlot:
        """Append a plot showing ``channels``; each channel added later also asks the link to log it."""
        p = ScrollingPlot(self._store, title=title, window_s=self.window.value(),
                          names_provider=self._names)
        p.set_paused(self.pause.isChecked())
        p.channels_changed.connect(lambda p=p: self._channels_changed(p))
        self.plots.append(p)
        self.splitter.addWidget(p)
        self._refresher.add(p)
        for c in channels:
            p.add_channel(c)
        return p

    def remove_last_plot(self) -> None:
        """Drop the bottom plot."""
        if self.plots:
            p = self.plots.pop()
            self._refresher.remove(p)
            p.setParent(None)
            p.deleteLater()

    def channels(self) -> list[str]:
        """Every variable shown in any plot."""
        out: list[str] = []
        for p in self.plots:
            out += [c for c in p.channels if c not in out]
        return out

    def _channels_changed(self, plot: ScrollingPlot) -> None:
        for c in plot.channels:
            if c not in self._store:
                self.subscribe_requested.emit(c)

    def _set_window(self, seconds: float) -> None:
        for p in self.plots:
            p.set_window(seconds)

    def _set_paused(self, paused: bool) -> None:
        for p in self.plots:
            p.set_paused(paused)
