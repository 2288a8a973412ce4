"""The UI boundary: every backend callback reaches Qt through a Qt ``Signal``.

Backend objects (``cfindi.link``, ``cfindi.mission``, the mock) emit plain
:class:`cfindi.link.events.Signal` callbacks on *their* threads (cflib receive thread, streamer,
mission worker). :class:`LinkBridge` subscribes to them and re-emits each as a Qt signal; Qt queues
the call to the UI thread because the bridge lives there (cfclient's rule: "always wrap callbacks
from the Crazyflie API through Qt signal/slots"). Panels connect only to the bridge.

High-rate telemetry is the one exception by design: samples are written into the thread-safe
:class:`cfindi.ui.viewmodels.TelemetryStore` on the link thread (a numpy row copy, no Qt), and plots pull
from it on their ``QTimer`` — never one Qt signal or redraw per packet. The bridge still counts
them and re-emits a throttled ``telemetry_rate`` for the status bar.
"""
from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from PySide6 import QtCore

from cfindi.ui.viewmodels import TelemetryStore


class LinkBridge(QtCore.QObject):
    """Re-emits backend callbacks as Qt signals on the UI thread."""

    state_changed = QtCore.Signal(str, str)      #: state name, detail text
    console_text = QtCore.Signal(str)            #: vehicle console text (or link log line)
    error = QtCore.Signal(str, str)              #: where, message
    param_changed = QtCore.Signal(str, object)   #: full name, value
    event = QtCore.Signal(str, object)           #: generic backend event: kind, payload
    telemetry_rate = QtCore.Signal(float)        #: samples/s, at most twice a second

    def __init__(self, store: TelemetryStore, parent: QtCore.QObject | None = None) -> None:
        super().__init__(parent)
        self.store = store
        self._lock = threading.Lock()
        self._samples = 0
        self._rate_t0 = time.monotonic()
        self._detach: list[Callable[[], None]] = []
        self.t0_host: float | None = None

    # ---- generic wiring ---------------------------------------------------------------------
    def forward(self, backend_signal: Any, qt_emit: Callable[..., None]) -> None:
        """Connect a backend signal (``.connect``/``.disconnect`` or cflib ``Caller``) to ``qt_emit``.

        ``qt_emit`` is a bound ``Signal.emit`` or any callable that itself only emits; it is
        disconnected again by :meth:`detach_all`.
        """
        if hasattr(backend_signal, "add_callback"):  # cflib Caller
            backend_signal.add_callback(qt_emit)
            self._detach.append(lambda: backend_signal.remove_callback(qt_emit))
        else:
            backend_signal.connect(qt_emit)
            self._detach.append(lambda: backend_signal.disconnect(qt_emit))

    def forward_event(self, backend_signal: Any, kind: str) -> None:
        """Forward ``backend_signal(payload)`` as ``event(kind, payload)``."""
        self.forward(backend_signal, lambda *a: self.event.emit(kind, a[0] if len(a) == 1 else a))

    def detach_all(self) -> None:
        """Disconnect everything :meth:`forward` connected (on disconnect / shutdown)."""
        for fn in self._detach:
            try:
                fn()
            except Exception:  # noqa: BLE001 - the backend may already be gone
                pass
        self._detach.clear()

    # ---- telemetry (link thread) ------------------------------------------------------------
    def on_sample(self, sample: Any) -> None:
        """Link-thread callback: store a ``cfindi.link`` ``Sample`` (``t_host`` based time axis)."""
        if self.t0_host is None:
            self.t0_host = sample.t_host
        self.push_values(sample.t_host - self.t0_host, sample.values)

    def push_values(self, t: float, values: dict[str, float]) -> None:
        """Store one frame of values at ``t`` [s since connection]; any thread."""
        self.store.push(t, values)
        with self._lock:
            self._samples += 1
            now = time.monotonic()
            dt = now - self._rate_t0
            if dt >= 0.5:
                rate = self._samples / dt
                self._samples = 0
                self._rate_t0 = now
            else:
                return
        self.telemetry_rate.emit(rate)

    # ---- helpers any thread may call --------------------------------------------------------
    def report_error(self, where: str, message: str) -> None:
        """Show an error to the user (thread-safe)."""
        self.error.emit(where, message)

    def log(self, text: str) -> None:
        """Add a line to the console panel (thread-safe)."""
        self.console_text.emit(text if text.endswith("\n") else text + "\n")
