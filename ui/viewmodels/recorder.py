"""GUI log recording: one telemetry stream -> the project's crash-safe flight log (cfindi.logs).

The stream's ``on_sample`` (cflib thread) only enqueues; a writer thread drains the queue into
:class:`cfindi.logs.LogWriter`, which flushes and fsyncs (a killed GUI leaves a readable log up
to its last second). Time column = the Crazyflie time ``t_cf`` [s]; events given in host time
are mapped onto it with the newest sample, as ``cfindi.mission.recorder`` does. No Qt here.
"""
from __future__ import annotations

import queue
import threading
from pathlib import Path
from typing import Any

from cfindi.logs.meta import LogBlock, LogMeta
from cfindi.logs.writer import LogWriter


class StreamRecorder:
    """Record ``stream`` (a ``cfindi.link.TelemetryStream``) into ``path`` (+ sidecar)."""

    def __init__(self, path: str | Path, stream: Any, meta: LogMeta) -> None:
        self.stream = stream
        meta.blocks = [LogBlock(b.name, b.period_ms, tuple(v for v, _ in b.variables))
                       for b in stream.plan.blocks]
        self.writer = LogWriter(path, list(stream.names), meta)
        self.rows = 0
        self.errors: list[str] = []
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._drain, name="cfindi-gui-recorder", daemon=True)
        self._thread.start()
        stream.on_sample.connect(self._q.put)

    @property
    def path(self) -> Path:
        """CSV path of the log."""
        return self.writer.path

    def _drain(self) -> None:
        while True:
            try:
                s = self._q.get(timeout=0.05)
            except queue.Empty:
                if self._stop.is_set():
                    return
                continue
            self._write(s)

    def _write(self, s: Any) -> None:
        try:
            self.writer.append(s.t_cf, s.values)
            self.rows += 1
        except Exception as exc:  # noqa: BLE001 - kept and shown by the panel, never lost
            self.errors.append(str(exc))

    def event(self, t_host: float, kind: str, **fields: Any) -> None:
        """Add an event (e.g. ``mass_attach`` with ``mass_kg``) at host time ``t_host`` [s]."""
        latest = self.stream.latest()
        t_cf = latest.t_cf + (t_host - latest.t_host) if latest is not None else 0.0
        self.writer.add_event(t_cf, kind, host_t=t_host, **fields)

    def close(self) -> Path:
        """Stop, drain, finalise the sidecar (complete) and stop the stream; returns the path."""
        self.stream.on_sample.disconnect(self._q.put)
        self._stop.set()
        self._thread.join(timeout=5.0)
        while not self._q.empty():
            self._write(self._q.get_nowait())
        self.writer.close()
        return self.writer.path
