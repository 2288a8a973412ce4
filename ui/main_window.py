"""Main window: connect bar (with the emergency stop) on top, live plots in the centre, docks.

Panels are registered in :data:`DOCKS` (cfclient's ``tabs/__init__.py`` list idea); each is built
with the shared :class:`cfindi.ui.context.AppContext` and only binds widgets to `cfindi` logic.
"""
from __future__ import annotations

import importlib

from PySide6 import QtCore, QtGui, QtWidgets

from cfindi.offboard import gcfreeze
from cfindi.ui.bridge import LinkBridge
from cfindi.ui.context import AppContext
from cfindi.ui.panels.console import ConsolePanel
from cfindi.ui.panels.plots import PlotsPanel
from cfindi.ui.tasks import TaskRunner
from cfindi.ui.viewmodels import TelemetryStore
from cfindi.ui.widgets.scrolling_plot import PlotRefresher

#: (module, class, dock title, area); a missing module is skipped and reported in the console.
DOCKS: tuple[tuple[str, str, str, str], ...] = (
    ("cfindi.ui.panels.vehicle", "VehiclePanel", "Vehicle", "right"),
    ("cfindi.ui.panels.flight", "FlightPanel", "Flight", "right"),
    ("cfindi.ui.panels.indi", "IndiPanel", "INDI parameters", "left"),
    ("cfindi.ui.panels.ident", "IdentPanel", "Identification", "left"),
    ("cfindi.ui.panels.disturbance", "DisturbancePanel", "Disturbance", "left"),
    ("cfindi.ui.panels.tune", "TunePanel", "Tune", "left"),
    ("cfindi.ui.panels.recording", "RecordingPanel", "Log recording", "bottom"),
    ("cfindi.ui.panels.params_all", "ParamsPanel", "Parameters, log blocks", "left"),
    ("cfindi.ui.panels.swarm", "SwarmPanel", "Swarm", "left"),
)

DEFAULT_PLOTS: tuple[tuple[str, ...], ...] = (
    ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z"),
    ("stateEstimate.roll", "stateEstimate.pitch", "stateEstimate.yaw"),
    ("gyro.x", "gyro.y", "gyro.z"),
)


class MainWindow(QtWidgets.QMainWindow):
    """The cfindi ground-station window."""

    def __init__(self, ctx: AppContext | None = None, *, fps: float = 40.0,
                 default_plots: bool = True, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("cfindi ground station")
        self._subs_pending: set[str] = set()  # names whose subscribe task is still running
        if ctx is None:
            store = TelemetryStore(seconds=60.0, rate_hz=100.0)
            ctx = AppContext(store=store, bridge=LinkBridge(store, self), tasks=TaskRunner(self),
                             refresher=PlotRefresher(fps, self))
        self.ctx = ctx
        self.panels: dict[str, QtWidgets.QWidget] = {}
        self.docks: dict[str, QtWidgets.QDockWidget] = {}

        self.console = ConsolePanel(ctx.bridge)
        self._add_dock("Console", self.console, "bottom")
        self.plots_panel = PlotsPanel(ctx.store, ctx.refresher, names_provider=self._variable_names)
        self.setCentralWidget(self.plots_panel)
        if default_plots:
            for chans in DEFAULT_PLOTS:
                self.plots_panel.add_plot(chans)
        self._build_connect_bar()
        for module, cls, title, area in DOCKS:
            try:
                panel = getattr(importlib.import_module(module), cls)(ctx)
            except ModuleNotFoundError as exc:
                ctx.bridge.log(f"panel {title} not available: {exc}")
                continue
            self.panels[cls] = panel
            self._add_dock(title, panel, area)
        self._tabify("left")
        self._tabify("right")
        self._tabify("bottom")

        self.status_rate = QtWidgets.QLabel("no telemetry")
        self.statusBar().addPermanentWidget(self.status_rate)
        ctx.bridge.telemetry_rate.connect(lambda r: self.status_rate.setText(f"{r:.0f} frames/s"))
        ctx.bridge.error.connect(self._show_error)
        ctx.tasks.failed.connect(lambda name, msg, tb: ctx.bridge.report_error(name, msg))
        ctx.tasks.failed.connect(lambda name, msg, tb: tb and ctx.bridge.log(tb.rstrip()))
        ctx.tasks.progress.connect(self._show_progress)
        ctx.refresher.on_error = ctx.bridge.report_error
        ctx.refresher.start()
        # a full GC pass over PySide6/pyqtgraph/numba objects held the UI thread 46 ms
        # (gc.callbacks in `cfindi bench gui`): freeze what exists now, for the window's life
        # (each flight's controller freezes again what exists at its take-off)
        gcfreeze.acquire()
        self._heap_frozen = True

    # ---- layout -----------------------------------------------------------------------------
    def _build_connect_bar(self) -> None:
        try:
            from cfindi.ui.panels.connect_bar import ConnectBar
        except ModuleNotFoundError as exc:
            self.ctx.bridge.log(f"connect bar not available: {exc}")
            self.connect_bar = None
            return
        self.connect_bar = ConnectBar(self.ctx)
        tb = QtWidgets.QToolBar("Connection")
        tb.setMovable(False)
        tb.setObjectName("connectionToolbar")
        tb.addWidget(self.connect_bar)
        self.addToolBar(QtCore.Qt.ToolBarArea.TopToolBarArea, tb)
        self.connect_bar.connected.connect(self._subscribe_plotted)
        self.plots_panel.subscribe_requested.connect(lambda name: self.subscribe([name]))
        # Emergency stop: always reachable, whatever widget has the focus.
        sc = QtGui.QShortcut(QtGui.QKeySequence(QtCore.Qt.Key.Key_Escape), self)
        sc.setContext(QtCore.Qt.ShortcutContext.ApplicationShortcut)
        sc.activated.connect(self.connect_bar.emergency_stop)
        self.estop_shortcut = sc

    def _add_dock(self, title: str, widget: QtWidgets.QWidget, area: str) -> None:
        dock = QtWidgets.QDockWidget(title, self)
        dock.setObjectName(f"dock_{title}")
        scroll = QtWidgets.QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setWidget(widget)
        dock.setWidget(scroll)
        where = {"left": QtCore.Qt.DockWidgetArea.LeftDockWidgetArea,
                 "right": QtCore.Qt.DockWidgetArea.RightDockWidgetArea,
                 "bottom": QtCore.Qt.DockWidgetArea.BottomDockWidgetArea}[area]
        self.addDockWidget(where, dock)
        dock.setProperty("cfindi_area", area)
        self.docks[title] = dock

    def _tabify(self, area: str) -> None:
        docks = [d for d in self.docks.values() if d.property("cfindi_area") == area]
        for a, b in zip(docks, docks[1:]):
            self.tabifyDockWidget(a, b)
        if docks:
            docks[0].raise_()

    def show_dock(self, title: str) -> None:
        """Bring a dock to the front (tests, menu)."""
        self.docks[title].show()
        self.docks[title].raise_()

    # ---- telemetry subscriptions --------------------------------------------------------------
    def subscribe(self, names: list[str], rate_hz: float = 100.0) -> None:
        """Ask the link to stream ``names`` (worker thread; unknown names are reported)."""
        session = self.ctx.session
        if session is None:
            return
        toc = set(session.log_names())
        unknown = [n for n in names if n not in toc]
        if unknown:
            self.ctx.bridge.report_error("plots", f"not in the vehicle's log TOC: {', '.join(unknown)}")
        pending = self._subs_pending  # names whose subscribe task is still running
        known = [n for n in names if n in toc and n not in session.subscribed and n not in pending]
        if known:
            key = "subscribe:" + ",".join(known)
            pending.update(known)

            def settle(_: object) -> None:
                pending.difference_update(known)

            self.ctx.tasks.run(key, lambda p: session.subscribe(known, rate_hz),
                               on_done=settle, on_error=settle)

    def _subscribe_plotted(self, session: object) -> None:
        chans = self.plots_panel.channels()
        if chans:
            self.subscribe(chans)

    # ---- status -----------------------------------------------------------------------------
    def _variable_names(self) -> list[str]:
        session = self.ctx.session
        names = set(self.ctx.store.names())
        if session is not None:
            try:
                names.update(session.log_names())
            except Exception as exc:  # noqa: BLE001 - shown, not fatal for the picker
                self.ctx.bridge.report_error("variables", str(exc))
        return sorted(names)

    def _show_error(self, where: str, message: str) -> None:
        self.statusBar().setStyleSheet("color: #c00000")
        self.statusBar().showMessage(f"ERROR [{where}] {message}", 15000)

    def _show_progress(self, name: str, frac: float, text: str) -> None:
        self.statusBar().setStyleSheet("")
        self.statusBar().showMessage(f"{name}: {100 * frac:.0f} % {text}", 5000)

    def closeEvent(self, event: QtGui.QCloseEvent) -> None:  # noqa: N802 - Qt API
        """Stop timers, let running tasks finish (a connect in progress becomes a session that is
        then closed), finalise a recording, disconnect and stop the embedded mock."""
        self.ctx.refresher.stop()
        session = self.ctx.session
        if session is not None and session.mission is not None:
            session.mission.cancel()  # the runner lands the vehicle
        self.ctx.tasks.wait(15000)
        QtCore.QCoreApplication.processEvents()  # deliver the finished tasks' results
        for p in self.panels.values():
            if hasattr(p, "shutdown"):
                p.shutdown()
        if self.connect_bar is not None:
            self.connect_bar.shutdown()
        self.ctx.tasks.wait(5000)
        if getattr(self, "_heap_frozen", False):
            self._heap_frozen = False
            gcfreeze.release()
        super().closeEvent(event)
