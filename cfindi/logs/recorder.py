"""Telemetry streams -> the project's crash-safe flight log, without stalling the link.

A stream's ``on_sample`` callback runs on cflib's receive thread: it only enqueues. A writer
thread drains the queue into :class:`cfindi.logs.LogWriter` (which flushes and fsyncs: a killed
process leaves a readable log up to its last second), so a slow disk never stalls the link.
Time column = the Crazyflie time ``t_cf`` [s]; events given in host time are mapped onto it with
the newest sample.

* :class:`QueuedLogRecorder`: the queue, writer thread, event mapping and close (base class;
  used by :class:`cfindi.mission.recorder.FlightRecorder`).
* :class:`StreamRecorder`: one stream's samples as they are (the GUI's log recording panel).

``stream`` is duck-typed as a :class:`cfindi.link.TelemetryStream`: ``on_sample`` (connect /
disconnect), ``names``, ``plan.blocks`` and ``latest()`` (a sample with ``t_cf``/``t_host`` [s]).
"""
from __future__ import annotations

import abc
import logging
import queue
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cfindi.logs.meta import LogBlock, LogMeta
from cfindi.logs.writer import LogWriter

_log = logging.getLogger(__name__)


def stream_blocks(*streams: Any) -> list[LogBlock]:
    """The sidecar's log blocks of every stream's plan (``None`` streams skipped)."""
    return [LogBlock(b.name, b.period_ms, tuple(v for v, _ in b.variables))
            for st in streams if st is not None for b in st.plan.blocks]


@dataclass(frozen=True)
class _Event:
    """A queued sidecar event (:meth:`QueuedLogRecorder.event`)."""

    t_cf: float
    t_host: float
    kind: str
    fields: dict[str, Any]


class QueuedLogRecorder(abc.ABC):
    """Queue + writer thread in front of ``writer`` (``None``: nothing is written to disk).

    Subclasses set up what ``_write`` needs, call ``super().__init__`` (which starts the thread),
    then connect their callbacks, which put items on ``self._q``; ``_write(item)`` runs on the
    writer thread (and on the closing thread for what is left at close).
    """

    def __init__(self, stream: Any, writer: LogWriter | None, thread_name: str) -> None:
        self.stream = stream
        self.writer = writer
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._drain, name=thread_name, daemon=True)
        self._thread.start()

    @abc.abstractmethod
    def _write(self, item: Any) -> None:
        """Write one queued item to the log (runs on the writer thread)."""

    def _drain(self) -> None:
        while True:
            try:
                item = self._q.get(timeout=0.05)
            except queue.Empty:
                if self._stop.is_set():
                    return
                continue
            self._dispatch(item)

    def sync(self, timeout: float = 5.0) -> bool:
        """Wait (wall time) until every item queued before this call has been written, so that
        what a reader sees next includes them (False on timeout or when the thread has ended)."""
        if not self._thread.is_alive():
            return False
        done = threading.Event()
        self._q.put(done)
        return done.wait(timeout)

    def _dispatch(self, item: Any) -> None:
        if isinstance(item, threading.Event):  # a sync() marker
            item.set()
            return
        try:
            if isinstance(item, _Event):
                self.writer.add_event(item.t_cf, item.kind, host_t=item.t_host, **item.fields)
            else:
                self._write(item)
        except Exception:  # noqa: BLE001 - one bad row/event must not end the recording
            _log.exception("flight log %s: writing failed", getattr(self.writer, "path", None))

    def event(self, t_host: float, kind: str, **fields: Any) -> None:
        """Add an event (step start, disturbance, ``mass_attach`` with ``mass_kg``, ...) at host
        time ``t_host`` [s], mapped onto the Crazyflie clock with the newest sample. Any thread,
        no I/O: the writer thread rewrites the sidecar (fsync'ed) in order with the rows."""
        if self.writer is None:
            return
        latest = self.stream.latest()
        t_cf = latest.t_cf + (t_host - latest.t_host) if latest is not None else 0.0
        self._q.put(_Event(t_cf, t_host, kind, fields))

    def _finish(self) -> Path | None:
        """Stop the thread, write what is still queued, finalise the log (sidecar complete).
        Callers disconnect their callbacks first."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        while not self._q.empty():
            self._dispatch(self._q.get_nowait())
        if self.writer is not None:
            self.writer.close()
            return self.writer.path
        return None


class StreamRecorder(QueuedLogRecorder):
    """Record ``stream``'s samples into ``path`` (+ sidecar ``meta``, its blocks filled in).

    ``rows`` counts the written samples; write errors are kept in ``errors`` (never raised on
    the writer thread) for the caller to show.
    """

    def __init__(self, path: str | Path, stream: Any, meta: LogMeta) -> None:
        meta.blocks = stream_blocks(stream)
        self.rows = 0
        self.errors: list[str] = []
        super().__init__(stream, LogWriter(path, list(stream.names), meta), "cfindi-gui-recorder")
        stream.on_sample.connect(self._q.put)

    @property
    def path(self) -> Path:
        """CSV path of the log."""
        return self.writer.path

    def _write(self, s: Any) -> None:
        try:
            self.writer.append(s.t_cf, s.values)
            self.rows += 1
        except Exception as exc:  # noqa: BLE001 - kept and shown by the caller, never lost
            self.errors.append(str(exc))

    def close(self) -> Path:
        """Stop, drain, finalise the sidecar (complete); returns the path."""
        self.stream.on_sample.disconnect(self._q.put)
        return self._finish()
