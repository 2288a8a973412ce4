"""Scrolling live plot of telemetry variables, redrawn on a timer from numpy ring buffers.

The pyqtgraph ``scrollingPlots.py`` idiom: the data live in :class:`cfindi.ui.viewmodels.TelemetryStore`
(fed from any thread); a :class:`PlotRefresher` ``QTimer`` on the UI thread calls
:meth:`ScrollingPlot.refresh`, which copies the visible window and calls ``setData``. Nothing is
drawn per packet, and a curve whose buffer did not change is not touched.
The x axis is time relative to the newest sample [s] (0 = now, negative = past).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from cfindi.ui.viewmodels import TelemetryStore

#: Okabe-Ito colour cycle (same as cfindi.plotting) extended with darker tones for > 8 curves.
COLORS: tuple[str, ...] = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9",
                           "#000000", "#882255", "#117733", "#332288", "#AA4499", "#999933")
BACKGROUND = "w"


class ScrollingPlot(QtWidgets.QWidget):
    """One plot panel showing any number of store variables over a sliding time window."""

    channels_changed = QtCore.Signal()

    def __init__(self, store: TelemetryStore, *, title: str = "", window_s: float = 10.0,
                 names_provider: Callable[[], Sequence[str]] | None = None,
                 parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self._store = store
        self._window = float(window_s)
        self._paused = False
        self._names_provider = names_provider or store.names
        self._curves: dict[str, pg.PlotDataItem] = {}
        self._versions: dict[str, int] = {}
        self._shown: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._t_end = 0.0
        self.redraws = 0  #: refreshes that changed at least one curve (for tests/bench)

        self.plot = pg.PlotWidget(background=BACKGROUND, title=title or None)
        # pg.GridItem, not showGrid(alpha=..): the axis grid costs ~11 ms per repaint on the raster
        # engine (measured, 1200x220 px); GridItem 0.3 ms.
        self.plot.addItem(pg.GridItem(pen=pg.mkPen("#e4e4e4"), textPen=None))
        self.plot.setLabel("bottom", "time [s]")
        self.plot.setDownsampling(mode="peak")
        self.plot.setClipToView(True)
        self.plot.setXRange(-self._window, 0, padding=0)
        # Own y auto-range with hysteresis (see _autorange_y): pyqtgraph's per-setData auto-range
        # re-lays out the axes every frame (p99 UI gap 40 ms vs 12 ms measured with 12 curves).
        self.plot.disableAutoRange()
        self.plot.getPlotItem().getAxis("left").setWidth(54)
        self._yrange: tuple[float, float] | None = None
        self.legend = self.plot.addLegend(offset=(5, 5))
        self._cursor = pg.InfiniteLine(angle=90, movable=False, pen=pg.mkPen("#888", width=1))
        self._cursor.setVisible(False)
        self.plot.addItem(self._cursor, ignoreBounds=True)
        self.readout = QtWidgets.QLabel("")
        self.readout.setObjectName("cursorReadout")
        self.plot.scene().sigMouseMoved.connect(self._mouse_moved)

        self.picker = QtWidgets.QComboBox()
        self.picker.setEditable(True)
        self.picker.setMinimumContentsLength(24)
        self.picker.setInsertPolicy(QtWidgets.QComboBox.InsertPolicy.NoInsert)
        self.picker.lineEdit().setPlaceholderText("variable, e.g. stateEstimate.z")
        self.picker.showPopup = self._refresh_names_then_popup  # type: ignore[method-assign]
        add = QtWidgets.QPushButton("Add")
        add.clicked.connect(lambda: self.add_channel(self.picker.currentText().strip()))
        self.picker.lineEdit().returnPressed.connect(add.click)
        clear = QtWidgets.QPushButton("Clear")
        clear.clicked.connect(self.clear_channels)
        bar = QtWidgets.QHBoxLayout()
        bar.addWidget(self.picker, 1)
        bar.addWidget(add)
        bar.addWidget(clear)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(2, 2, 2, 2)
        lay.addLayout(bar)
        lay.addWidget(self.plot, 1)
        lay.addWidget(self.readout)

    # ---- channels ---------------------------------------------------------------------------
    @property
    def channels(self) -> list[str]:
        """Variables shown, in insertion order."""
        return list(self._curves)

    def add_channel(self, name: str) -> None:
        """Show variable ``name`` (no-op if empty or already shown)."""
        if not name or name in self._curves:
            return
        color = COLORS[len(self._curves) % len(COLORS)]
        # width 1 (cosmetic): the raster engine draws it ~3.5x faster than width 2 (measured)
        self._curves[name] = self.plot.plot([], [], pen=pg.mkPen(color, width=1), name=name)
        self._versions[name] = -1
        self.channels_changed.emit()

    def remove_channel(self, name: str) -> None:
        """Stop showing ``name``."""
        item = self._curves.pop(name, None)
        if item is not None:
            self.plot.removeItem(item)
            self.legend.removeItem(item)
            self._versions.pop(name, None)
            self._shown.pop(name, None)
            self.channels_changed.emit()

    def clear_channels(self) -> None:
        """Remove every curve."""
        for name in list(self._curves):
            self.remove_channel(name)

    def _refresh_names_then_popup(self) -> None:
        text = self.picker.currentText()
        self.picker.blockSignals(True)
        self.picker.clear()
        self.picker.addItems(list(self._names_provider()))
        self.picker.setEditText(text)
        self.picker.blockSignals(False)
        QtWidgets.QComboBox.showPopup(self.picker)

    # ---- time window / pause ----------------------------------------------------------------
    @property
    def window_s(self) -> float:
        """Visible time span [s]."""
        return self._window

    def set_window(self, seconds: float) -> None:
        """Show the last ``seconds`` of data."""
        self._window = max(float(seconds), 0.1)
        self.plot.setXRange(-self._window, 0, padding=0)
        for k in self._versions:
            self._versions[k] = -1

    @property
    def paused(self) -> bool:
        """True while the plot is frozen (data keep arriving in the store)."""
        return self._paused

    def set_paused(self, paused: bool) -> None:
        """Freeze or resume the display; while paused the user may zoom and pan freely."""
        self._paused = bool(paused)
        if not paused:
            self._yrange = None
            self.plot.setXRange(-self._window, 0, padding=0)
            for k in self._versions:
                self._versions[k] = -1

    # ---- redraw -----------------------------------------------------------------------------
    def refresh(self) -> bool:
        """Copy the visible window of every curve from the store; returns True if anything changed."""
        if self._paused or not self._curves:
            return False
        t_end = self._store.t_last
        if not np.isfinite(t_end):
            return False
        changed = False
        for name, item in self._curves.items():
            ver = self._store.version(name)
            if ver == self._versions.get(name) and t_end == self._t_end:
                continue
            t, y = self._store.window(name, self._window, t_end)
            self._shown[name] = (t, y)
            item.setData(t - t_end, y)
            self._versions[name] = ver
            changed = True
        self._t_end = t_end
        if changed:
            self._autorange_y()
            self.redraws += 1
        return changed

    def _autorange_y(self) -> None:
        """Grow the y range at once when data leave it; shrink only when they use < 40 % of it."""
        lo, hi = np.inf, -np.inf
        for _, y in self._shown.values():
            if len(y):
                finite = y[np.isfinite(y)]
                if len(finite):
                    lo, hi = min(lo, float(finite.min())), max(hi, float(finite.max()))
        if not np.isfinite(lo):
            return
        span = max(hi - lo, 1e-9 + 1e-6 * max(abs(lo), abs(hi)))
        cur = self._yrange
        if cur is not None and cur[0] <= lo and hi <= cur[1] and span >= 0.4 * (cur[1] - cur[0]):
            return
        pad = 0.1 * span
        self._yrange = (lo - pad, hi + pad)
        self.plot.setYRange(*self._yrange, padding=0)

    def shown_data(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """The ``(t, y)`` arrays last handed to the curve (absolute time)."""
        return self._shown.get(name, (np.empty(0), np.empty(0)))

    # ---- cursor read-out ---------------------------------------------------------------------
    def readout_at(self, x_rel: float) -> dict[str, float]:
        """Values of every shown curve at relative time ``x_rel`` [s] (nearest sample)."""
        out: dict[str, float] = {}
        t_abs = self._t_end + x_rel
        for name, (t, y) in self._shown.items():
            if len(t):
                i = int(np.clip(np.searchsorted(t, t_abs), 0, len(t) - 1))
                if i > 0 and abs(t[i - 1] - t_abs) < abs(t[i] - t_abs):
                    i -= 1
                out[name] = float(y[i])
        return out

    def show_cursor(self, x_rel: float) -> None:
        """Place the cursor line at ``x_rel`` and update the read-out label."""
        self._cursor.setPos(x_rel)
        self._cursor.setVisible(True)
        vals = self.readout_at(x_rel)
        parts = [f"t={x_rel:+.2f} s"] + [f"{k}={v:.4g}" for k, v in vals.items()]
        self.readout.setText("   ".join(parts))

    def _mouse_moved(self, pos: QtCore.QPointF) -> None:
        vb = self.plot.getPlotItem().vb
        if self.plot.sceneBoundingRect().contains(pos):
            self.show_cursor(vb.mapSceneToView(pos).x())


class PlotRefresher(QtCore.QObject):
    """One UI-thread ``QTimer`` that refreshes a set of plots at ``fps`` (default 30)."""

    def __init__(self, fps: float = 30.0, parent: QtCore.QObject | None = None) -> None:
        super().__init__(parent)
        self._plots: list[ScrollingPlot] = []
        self._extra: list[Callable[[], object]] = []
        #: called with (where, message) when a plot or callback raises (once per distinct error)
        self.on_error: Callable[[str, str], object] | None = None
        self._reported: set[str] = set()
        self.timer = QtCore.QTimer(self)
        self.timer.setTimerType(QtCore.Qt.TimerType.PreciseTimer)
        self.timer.setInterval(max(int(1000.0 / fps), 1))
        self.timer.timeout.connect(self.tick)

    def add(self, plot: ScrollingPlot) -> None:
        """Refresh ``plot`` on every tick."""
        self._plots.append(plot)

    def remove(self, plot: ScrollingPlot) -> None:
        """Stop refreshing ``plot``."""
        if plot in self._plots:
            self._plots.remove(plot)

    def add_callback(self, fn: Callable[[], object]) -> None:
        """Also call ``fn`` on every tick (vehicle view, status labels)."""
        self._extra.append(fn)

    def start(self) -> None:
        """Start the timer."""
        self.timer.start()

    def stop(self) -> None:
        """Stop the timer."""
        self.timer.stop()

    def tick(self) -> None:
        """Refresh every registered plot and callback once; one failing does not stop the others."""
        for fn in [p.refresh for p in self._plots] + self._extra:
            try:
                fn()
            except Exception as exc:  # noqa: BLE001 - reported to the user (once), never hidden
                msg = f"{type(exc).__name__}: {exc}"
                if msg not in self._reported:
                    self._reported.add(msg)
                    if self.on_error is not None:
                        self.on_error("display", msg)
                    else:
                        raise
