"""Connect bar: scan, URI, connect, embedded mock (with fault options), link status, E-STOP.

Status labels (state, latency, battery, supervisor) are refreshed on the plot timer from the
telemetry store and ``Vehicle.stats()``; state changes arrive through the bridge.
"""
from __future__ import annotations

import math
from typing import Any

from PySide6 import QtCore, QtWidgets

from cfindi.fw import link_names as N
from cfindi.ui.context import AppContext
from cfindi.ui.session import Session, scan, supervisor_flags

DEFAULT_URI = "udp://127.0.0.1:19850"


def _spin(lo: float, hi: float, val: float, suffix: str, decimals: int = 1) -> QtWidgets.QDoubleSpinBox:
    s = QtWidgets.QDoubleSpinBox()
    s.setRange(lo, hi)
    s.setDecimals(decimals)
    s.setValue(val)
    s.setSuffix(suffix)
    return s


class MockOptions(QtWidgets.QWidget):
    """Options of the embedded mock: controller, seed, link faults (``cfindi.mock.faults.FaultConfig``)."""

    def __init__(self, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.controller = QtWidgets.QComboBox()
        self.controller.addItem("INDI (3)", 3)
        self.controller.addItem("PID (1)", 1)
        self.separate = QtWidgets.QCheckBox("separate process (keeps its 1 kHz loop off the GUI)")
        self.separate.setChecked(True)
        self.seed = QtWidgets.QSpinBox()
        self.seed.setRange(0, 1_000_000)
        self.loss_in = _spin(0, 100, 0, " %")
        self.loss_out = _spin(0, 100, 0, " %")
        self.latency = _spin(0, 1000, 0, " ms")
        self.jitter = _spin(0, 1000, 0, " ms")
        self.added_mass = _spin(0, 50, 0, " g")
        self.wind_x = _spin(-5, 5, 0, " m/s")
        form = QtWidgets.QFormLayout(self)
        form.addRow(self.separate)
        form.addRow("controller", self.controller)
        form.addRow("seed", self.seed)
        form.addRow("loss to vehicle", self.loss_in)
        form.addRow("loss from vehicle", self.loss_out)
        form.addRow("latency", self.latency)
        form.addRow("jitter", self.jitter)
        form.addRow("attached mass at start", self.added_mass)
        form.addRow("wind x at start (world)", self.wind_x)

    def fault_kwargs(self) -> dict[str, float]:
        """Keyword arguments of ``cfindi.mock.faults.FaultConfig`` (probabilities 0..1, ms)."""
        return {"loss_in": self.loss_in.value() / 100.0, "loss_out": self.loss_out.value() / 100.0,
                "latency_ms": self.latency.value(), "jitter_ms": self.jitter.value()}


class ConnectBar(QtWidgets.QWidget):
    """Toolbar widget; owns the session life cycle (connect / disconnect / embedded mock)."""

    connected = QtCore.Signal(object)    #: Session
    disconnected = QtCore.Signal()

    def __init__(self, ctx: AppContext, parent: QtWidgets.QWidget | None = None) -> None:
        super().__init__(parent)
        self.ctx = ctx
        self.scan_btn = QtWidgets.QPushButton("Scan")
        self.uri = QtWidgets.QComboBox()
        self.uri.setEditable(True)
        self.uri.setMinimumContentsLength(28)
        self.uri.addItem(DEFAULT_URI)
        self.connect_btn = QtWidgets.QPushButton("Connect")
        self.mock_btn = QtWidgets.QPushButton("Start embedded mock")
        self.mock_opts_btn = QtWidgets.QToolButton()
        self.mock_opts_btn.setText("Mock options")
        self.mock_opts_btn.setPopupMode(QtWidgets.QToolButton.ToolButtonPopupMode.InstantPopup)
        self.mock_options = MockOptions()
        menu = QtWidgets.QMenu(self)
        act = QtWidgets.QWidgetAction(menu)
        act.setDefaultWidget(self.mock_options)
        menu.addAction(act)
        self.mock_opts_btn.setMenu(menu)
        self.state_lbl = QtWidgets.QLabel("disconnected")
        self.state_lbl.setObjectName("linkState")
        self.latency_lbl = QtWidgets.QLabel("latency –")
        self.battery_lbl = QtWidgets.QLabel("battery –")
        self.super_lbl = QtWidgets.QLabel("supervisor –")
        self.estop_btn = QtWidgets.QPushButton("EMERGENCY STOP (Esc)")
        self.estop_btn.setObjectName("estop")
        self.estop_btn.setStyleSheet("QPushButton#estop { background: #c00000; color: white; "
                                     "font-weight: bold; padding: 4px 12px; }")
        self.estop_btn.setFocusPolicy(QtCore.Qt.FocusPolicy.NoFocus)
        lay = QtWidgets.QHBoxLayout(self)
        lay.setContentsMargins(2, 2, 2, 2)
        for w in (self.scan_btn, self.uri, self.connect_btn, self.mock_btn, self.mock_opts_btn,
                  self.state_lbl, self.latency_lbl, self.battery_lbl, self.super_lbl):
            lay.addWidget(w)
        lay.addStretch(1)
        lay.addWidget(self.estop_btn)

        self.scan_btn.clicked.connect(self.scan_clicked)
        self.connect_btn.clicked.connect(self.connect_clicked)
        self.mock_btn.clicked.connect(lambda: self.start_mock(connect=True))
        self.estop_btn.clicked.connect(self.emergency_stop)
        ctx.bridge.state_changed.connect(self._state_changed)
        ctx.refresher.add_callback(self._tick)
        self._tick_n = 0
        self.estop_count = 0

    # ---- scan / connect ---------------------------------------------------------------------
    def scan_clicked(self) -> None:
        """Scan radio and udp interfaces in a worker; results fill the URI list."""
        self.scan_btn.setEnabled(False)
        self.ctx.bridge.log("scanning interfaces (radio, udp, usb) ...")

        def done(uris: list[str]) -> None:
            self.scan_btn.setEnabled(True)
            current = self.uri.currentText()
            self.uri.clear()
            self.uri.addItems(uris or [current])
            self.uri.setCurrentText(uris[0] if uris else current)
            self.ctx.bridge.log(f"scan found: {', '.join(uris) or 'nothing'}")

        self.ctx.tasks.run("scan", lambda progress: scan(), on_done=done,
                           on_error=lambda m: self.scan_btn.setEnabled(True))

    def connect_clicked(self) -> None:
        """Connect to the URI field, or disconnect when connected."""
        if self.ctx.session is not None:
            if self.ctx.session.lost:
                self.reconnect_session()
            else:
                self.disconnect_session()
            return
        uri = self.uri.currentText().strip()
        self.ctx.store.clear()  # a new time axis starts with the new connection
        self._set_busy(True, f"connecting to {uri} ...")

        def work(progress: Any) -> Session:
            progress(0.1, f"connecting {uri}")
            return Session(uri, self.ctx.bridge).open(timeout=5.0)

        self.ctx.tasks.run("connect", work, on_done=self._on_connected,
                           on_error=lambda m: self._set_busy(False, "disconnected"))

    def _on_connected(self, session: Session) -> None:
        self.ctx.session = session
        self._set_busy(False, f"connected {session.uri}")
        self.connect_btn.setText("Disconnect")
        self.ctx.bridge.log(f"connected to {session.uri} in {session.vehicle.stats().connect_time_s:.2f} s")
        self.connected.emit(session)
        opts = self.mock_options
        start = {}
        if opts.added_mass.value() > 0:
            start[N.SIM_ADD_MASS] = opts.added_mass.value() / 1000.0
        if opts.wind_x.value() != 0:
            start[N.SIM_WIND[0]] = opts.wind_x.value()
        if self.ctx.mock is not None and session.uri == self.ctx.mock.uri and start:
            self.ctx.tasks.run("mock-disturbance", lambda p: [session.vehicle.params.set(k, v)
                                                              for k, v in start.items()],
                               on_done=lambda r: self.ctx.bridge.log(
                                   "mock disturbance at start: " + ", ".join(
                                       f"{k} = {v:g}" for k, v in start.items())))

    def reconnect_session(self) -> None:
        """Reconnect a lost link in a worker (the vehicle's bounded reconnect)."""
        session = self.ctx.session
        self._set_busy(True, f"reconnecting {session.uri} ...")
        self.ctx.tasks.run("reconnect", lambda p: session.reconnect(5.0),
                           on_done=lambda s: (self._set_busy(False, f"connected {s.uri}"),
                                              self.connect_btn.setText("Disconnect"),
                                              self.ctx.bridge.log(f"reconnected to {s.uri}")),
                           on_error=lambda m: self._set_busy(False, "lost"))

    def disconnect_session(self) -> None:
        """Close the session in a worker (cflib joins its threads); refused while a mission flies."""
        if self.ctx.session is not None and self.ctx.session.mission is not None:
            self.ctx.bridge.report_error("disconnect", "a mission is running: cancel it (it lands) "
                                         "or use the emergency stop first")
            return
        session, self.ctx.session = self.ctx.session, None
        self.connect_btn.setText("Connect")
        self.disconnected.emit()
        if session is not None:
            self.ctx.tasks.run("disconnect", lambda p: session.close())

    def _set_busy(self, busy: bool, text: str) -> None:
        self.connect_btn.setEnabled(not busy)
        self.mock_btn.setEnabled(not busy)
        self.state_lbl.setText(text)

    # ---- embedded mock ----------------------------------------------------------------------
    def start_mock(self, connect: bool = True) -> None:
        """Start (or stop, if running) the embedded mock on an ephemeral port, then connect."""
        if self.ctx.mock is not None:
            self.stop_mock()
            return
        opts = self.mock_options

        separate = opts.separate.isChecked()

        def work(progress: Any) -> Any:
            from cfindi.mock import FaultConfig

            faults = FaultConfig(**opts.fault_kwargs()).validate()
            progress(0.2, "starting mock")
            if separate:
                from cfindi.mock import MockProcess

                return MockProcess(controller=int(opts.controller.currentData()),
                                   seed=int(opts.seed.value()),
                                   faults={k: v for k, v in opts.fault_kwargs().items() if v})
            from cfindi.mock import MockCrazyflie

            return MockCrazyflie(port=0, speed="realtime", controller=int(opts.controller.currentData()),
                                 seed=int(opts.seed.value()), faults=faults)

        def done(mock: Any) -> None:
            self.ctx.mock = mock
            self.mock_btn.setText("Stop embedded mock")
            self.uri.setCurrentText(mock.uri)
            self.ctx.bridge.log(f"embedded mock listening on {mock.uri}")
            if connect:
                self.connect_clicked()

        self.ctx.tasks.run("mock", work, on_done=done)

    def stop_mock(self) -> None:
        """Disconnect (if connected to it), then stop the embedded mock — in that order, in one
        worker: stopping the peer while cflib is still closing the link can deadlock cflib
        (its link-error callback joins the ping thread that waits for the send lock)."""
        session = self.ctx.session
        if session is not None and self.ctx.mock is not None and session.uri == self.ctx.mock.uri:
            if session.mission is not None:
                self.ctx.bridge.report_error("mock", "a mission is running: cancel it first")
                return
            self.ctx.session = None
            self.connect_btn.setText("Connect")
            self.disconnected.emit()
        else:
            session = None
        mock, self.ctx.mock = self.ctx.mock, None
        self.mock_btn.setText("Start embedded mock")

        def work(progress: Any) -> None:
            if session is not None:
                session.close()
            if mock is not None:
                mock.stop()

        self.ctx.tasks.run("mock-stop", work)

    # ---- emergency stop ---------------------------------------------------------------------
    def emergency_stop(self) -> None:
        """Motors off now (latched). Never blocks; works whatever else is running."""
        self.estop_count += 1
        session = self.ctx.session
        if session is None:
            self.ctx.bridge.report_error("emergency stop", "not connected: nothing to stop")
            return
        if session.mission is not None:
            session.mission.emergency_stop()  # the runner's controller latches ESTOP too
        if session.offboard is not None:
            session.offboard.request_estop()
        session.vehicle.emergency_stop()
        self.ctx.bridge.log("EMERGENCY STOP sent (motors off, latched; reboot the vehicle to fly again)")
        self.super_lbl.setText("EMERGENCY STOP")

    # ---- status -----------------------------------------------------------------------------
    def _state_changed(self, state: str, detail: str) -> None:
        self.state_lbl.setText(state + (f": {detail}" if detail else ""))
        if state == "lost":
            self.connect_btn.setText("Reconnect")
            self.ctx.bridge.report_error("link", f"link lost{': ' + detail if detail else ''}")

    def _tick(self) -> None:
        self._tick_n += 1
        if self._tick_n % 10:
            return  # status labels at ~4 Hz
        session = self.ctx.session
        if session is None:
            return
        st = self.ctx.store
        vb = st.latest(N.VBAT)
        if vb is not None:
            self.battery_lbl.setText(f"battery {vb:.2f} V")
        flags = supervisor_flags(st.latest("supervisor.info"))
        if flags and self.super_lbl.text() != "EMERGENCY STOP":
            words = [k for k in ("is_armed", "is_flying", "is_locked", "is_crashed", "is_tumbled")
                     if flags.get(k)]
            self.super_lbl.setText("supervisor " + (", ".join(w[3:] for w in words) or "idle"))
        stats = session.vehicle.stats()
        lat = stats.latency_p95_ms
        self.latency_lbl.setText("latency –" if not math.isfinite(lat) else f"latency {lat:.1f} ms")

    def shutdown(self) -> None:
        """Close the session and the mock synchronously (window close); a running mission is
        cancelled first (the runner lands the vehicle) and given up to 15 s."""
        if self.ctx.session is not None and self.ctx.session.mission is not None:
            self.ctx.session.mission.cancel()
            self.ctx.tasks.wait(15000)
        session, self.ctx.session = self.ctx.session, None
        if session is not None:
            session.close()
        mock, self.ctx.mock = self.ctx.mock, None
        if mock is not None:
            mock.stop()
