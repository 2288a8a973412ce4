"""Run long work off the UI thread, with progress and errors delivered as Qt signals.

``TaskRunner.run(fn, *args, on_done=..., name=...)`` executes ``fn(progress, *args)`` on a
``QThreadPool`` worker. ``progress(fraction, text)`` may be called from the worker at any rate;
it reaches the UI through a queued signal. The result or the exception (never swallowed) comes
back on the UI thread: ``on_done(result)`` or the runner's ``failed`` signal (name, message).
"""
from __future__ import annotations

import traceback
from collections.abc import Callable
from typing import Any

from PySide6 import QtCore

Progress = Callable[[float, str], None]


class _Signals(QtCore.QObject):
    progress = QtCore.Signal(str, float, str)
    done = QtCore.Signal(str, object)
    failed = QtCore.Signal(str, str, str)


class _Job(QtCore.QRunnable):
    def __init__(self, name: str, fn: Callable[..., Any], args: tuple, sig: _Signals) -> None:
        super().__init__()
        self.name, self.fn, self.args, self.sig = name, fn, args, sig
        self.setAutoDelete(True)

    def run(self) -> None:
        try:
            result = self.fn(lambda f, text="": self.sig.progress.emit(self.name, float(f), str(text)),
                             *self.args)
        except BaseException as exc:  # noqa: BLE001 - shown to the user, with its traceback logged
            self.sig.failed.emit(self.name, f"{type(exc).__name__}: {exc}", traceback.format_exc())
        else:
            self.sig.done.emit(self.name, result)


class TaskRunner(QtCore.QObject):
    """Thread pool plus bookkeeping of running task names (one task per name at a time)."""

    progress = QtCore.Signal(str, float, str)   #: name, fraction 0..1, text
    started = QtCore.Signal(str)                #: name
    finished = QtCore.Signal(str, object)       #: name, result
    failed = QtCore.Signal(str, str, str)       #: name, message, traceback

    def __init__(self, parent: QtCore.QObject | None = None, max_threads: int = 4) -> None:
        super().__init__(parent)
        self.pool = QtCore.QThreadPool(self)
        self.pool.setMaxThreadCount(max_threads)
        self._sig = _Signals()
        self._sig.progress.connect(self.progress)
        self._sig.done.connect(self._on_done)
        self._sig.failed.connect(self._on_failed)
        self._callbacks: dict[str, tuple[Callable[[Any], None] | None,
                                         Callable[[str], None] | None]] = {}

    def running(self, name: str) -> bool:
        """True while a task called ``name`` has not finished."""
        return name in self._callbacks

    def run(self, name: str, fn: Callable[..., Any], *args: Any,
            on_done: Callable[[Any], None] | None = None,
            on_error: Callable[[str], None] | None = None) -> bool:
        """Start ``fn(progress, *args)``; returns False (and starts nothing, telling the user
        through ``failed``) if a task called ``name`` is still running."""
        if name in self._callbacks:
            self.failed.emit(name, f"{name} is still running; wait for it to finish", "")
            return False
        self._callbacks[name] = (on_done, on_error)
        self.started.emit(name)
        self.pool.start(_Job(name, fn, args, self._sig))
        return True

    def _on_done(self, name: str, result: object) -> None:
        cb, _ = self._callbacks.pop(name, (None, None))
        self.finished.emit(name, result)
        if cb is not None:
            try:
                cb(result)
            except Exception as exc:  # noqa: BLE001 - a failing result handler is shown too
                self.failed.emit(name, f"{type(exc).__name__}: {exc}", traceback.format_exc())

    def _on_failed(self, name: str, message: str, tb: str) -> None:
        _, eb = self._callbacks.pop(name, (None, None))
        self.failed.emit(name, message, tb)
        if eb is not None:
            eb(message)

    def wait(self, msecs: int = 10000) -> bool:
        """Block until every task finished (tests, shutdown)."""
        return self.pool.waitForDone(msecs)
