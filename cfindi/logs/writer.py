"""Incremental, crash-safe writer of the cfindi flight-log format (CSV + JSON sidecar).

Crash safety: rows go to the OS at least every ``flush_interval_s`` of wall-clock time and are
fsync'ed at least every ``fsync_interval_s``, so a killed process (SIGKILL, crash) leaves every row
written up to about one second before; the reader drops a partial last row. The sidecar is written
atomically when the writer opens (``complete: false``), rewritten when events are added, and
finalised on :meth:`LogWriter.close` (``complete: true``, sample count, end time).

Usage::

    meta = LogMeta(source="sim", vehicle={"name": "cf21"}, params={"ctrlINDI.g1_p": 0.0066146})
    with LogWriter("out/flight.csv", ["gyro.x", "gyro.y", "acc.z"], meta) as w:
        w.append(0.002, {"gyro.x": 0.1, "acc.z": 1.0})   # missing keys -> empty cell (not sampled)
        w.append_rows(t, X)                               # bulk: t (N,), X (N, ncol); NaN -> empty
        w.add_event(2.0, "mass_attach", mass_kg=0.005)
"""
from __future__ import annotations

import logging
import math
import threading
import time as _time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cfindi.errors import LogFormatError
from cfindi.logs.meta import TIME_COLUMN, LogMeta, sidecar_path, write_sidecar

_log = logging.getLogger(__name__)


def default_units(columns: Sequence[str]) -> dict[str, str]:
    """Firmware units of the known firmware variable names among ``columns`` (from cfindi.fw)."""
    from cfindi.fw import names as fwnames
    from cfindi.fw import toc

    units: dict[str, str] = {}
    table = {v.name: v.unit for v in toc.LOG_VARS}
    for v in fwnames.INDI_LOGS:
        table.setdefault(v.name, v.unit)
    for c in columns:
        if table.get(c):
            units[c] = table[c]
    return units


class LogWriter:
    """Append rows to ``path`` (CSV) and keep its sidecar ``path.with_suffix('.json')`` current.

    ``columns`` are the firmware variable names in file order; the time column ``time`` [s] is
    added in front. Thread-safe (several log-block callbacks may append concurrently).

    :meth:`append` rows with the *same* time stamp are merged into one row (two log blocks
    sampled at the same firmware tick). The newest row, and all rows within
    ``reorder_window_s`` [s] of log time before it (default 0), wait in memory so late rows can
    still be merged or put in order; a row older than an already written row is refused
    (LogFormatError). Waiting rows are written by :meth:`flush`/:meth:`close`.
    """

    def __init__(self, path: str | Path, columns: Sequence[str], meta: LogMeta | None = None, *,
                 flush_interval_s: float = 0.5, fsync_interval_s: float = 1.0,
                 float_format: str = "%.10g", reorder_window_s: float = 0.0) -> None:
        self.path = Path(path)
        cols = [str(c) for c in columns]
        bad = [c for c in cols if not c or "," in c or "\n" in c or c == TIME_COLUMN]
        if bad:
            raise LogFormatError(f"invalid column names for a log: {bad!r}")
        if len(set(cols)) != len(cols):
            raise LogFormatError("duplicate column names: "
                                 + ", ".join(sorted({c for c in cols if cols.count(c) > 1})))
        self.columns: list[str] = cols
        self._index = {c: i for i, c in enumerate(cols)}
        self.meta = meta or LogMeta()
        units = default_units(cols)
        units.update(self.meta.units)
        units.setdefault(TIME_COLUMN, "s")
        self.meta.units = units
        self._fmt = float_format
        self._row_fmt = "%.6f" + ("," + float_format) * len(cols) + "\n"
        self._flush_dt = float(flush_interval_s)
        self._fsync_dt = float(fsync_interval_s)
        self._lock = threading.Lock()
        self._n = 0
        self._t_last: float | None = None
        self._window = float(reorder_window_s)
        self._pending: dict[float, np.ndarray] = {}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "w", encoding="utf-8", newline="\n")
        self._fh.write(",".join([TIME_COLUMN, *cols]) + "\n")
        self._fh.flush()
        now = _time.monotonic()
        self._last_flush = now
        self._last_fsync = now
        self._write_meta(complete=False)

    # --- rows ------------------------------------------------------------------------------
    def append(self, t: float, values: Mapping[str, float] | Sequence[float]) -> None:
        """Append one row at time ``t`` [s]. A mapping may omit columns (written empty)."""
        try:
            if isinstance(values, Mapping):
                unknown = [k for k in values if k not in self._index]
                if unknown:
                    raise LogFormatError(f"{self.path}: not a column of this log: {unknown!r}")
                row = [math.nan] * len(self.columns)
                for k, v in values.items():
                    row[self._index[k]] = float(v)
            else:
                row = [float(v) for v in values]
        except (TypeError, ValueError) as exc:
            raise LogFormatError(f"{self.path}: non-numeric log value: {exc}") from exc
        if len(row) != len(self.columns):
            raise LogFormatError(f"{self.path}: row has {len(row)} values, "
                                 f"log has {len(self.columns)} columns")
        self._stage(float(t), np.asarray(row, dtype=float))

    def _stage(self, t: float, row: np.ndarray) -> None:
        if not np.isfinite(t):
            raise LogFormatError(f"{self.path}: non-finite time stamp")
        with self._lock:
            if self._fh is None:
                raise LogFormatError(f"{self.path}: log writer is closed")
            if self._t_last is not None and t <= self._t_last:
                raise LogFormatError(
                    f"{self.path}: row at t = {t!r} s arrived after t = {self._t_last!r} s was "
                    f"written (reorder window {self._window} s)")
            old = self._pending.get(t)
            if old is None:
                self._pending[t] = row
            else:
                self._pending[t] = np.where(np.isnan(row), old, row)
            newest = max(self._pending)
            ready = sorted(k for k in self._pending if k < newest - self._window)
            if ready:
                self._write_locked(np.asarray(ready), np.stack([self._pending.pop(k)
                                                                for k in ready]))

    def _drain_locked(self) -> None:
        if self._pending:
            ks = sorted(self._pending)
            self._write_locked(np.asarray(ks), np.stack([self._pending.pop(k) for k in ks]))

    def append_rows(self, t: np.ndarray, X: np.ndarray) -> None:
        """Append many rows: ``t`` shape (N,) [s], ``X`` shape (N, len(columns)); NaN -> empty."""
        t = np.asarray(t, dtype=float).reshape(-1)
        X = np.asarray(X, dtype=float).reshape(t.shape[0], -1)
        if X.shape[1] != len(self.columns):
            raise LogFormatError(f"{self.path}: rows have {X.shape[1]} values, "
                                 f"log has {len(self.columns)} columns")
        if not np.all(np.isfinite(t)):
            raise LogFormatError(f"{self.path}: non-finite time stamp")
        with self._lock:
            pending = bool(self._pending)
        if pending:
            for ti, row in zip(t.tolist(), X):
                self._stage(ti, row)
            return
        with self._lock:
            self._write_locked(t, X)

    def _write_locked(self, t: np.ndarray, X: np.ndarray) -> None:
        if self._fh is None:
            raise LogFormatError(f"{self.path}: log writer is closed")
        prev = self._t_last
        if (prev is not None and t[0] <= prev) or (t.size > 1 and np.any(np.diff(t) <= 0)):
            raise LogFormatError(f"{self.path}: time must increase strictly "
                                 f"(got {t[0]!r} after {prev!r})")
        fmt = self._row_fmt
        # NaN means "not sampled in this row": written as an empty cell.
        text = "".join(fmt % (ti, *row) for ti, row in zip(t.tolist(), X.tolist()))
        text = text.replace(",nan", ",").replace(",-nan", ",")
        self._fh.write(text)
        self._n += t.shape[0]
        self._t_last = float(t[-1])
        self._maybe_flush()

    def _maybe_flush(self) -> None:
        now = _time.monotonic()
        if now - self._last_flush >= self._flush_dt:
            self._fh.flush()
            self._last_flush = now
            if now - self._last_fsync >= self._fsync_dt:
                import os

                os.fsync(self._fh.fileno())
                self._last_fsync = now

    # --- metadata --------------------------------------------------------------------------
    def add_event(self, t: float, kind: str, **fields: Any) -> None:
        """Record a time-stamped event (e.g. ``mass_attach``) in the sidecar (written at once)."""
        with self._lock:
            self.meta.events.append({"t": float(t), "kind": str(kind), **fields})
            self._write_meta(complete=self._fh is None)  # after close: still complete

    def update_meta(self, **fields: Any) -> None:
        """Replace sidecar fields (e.g. ``params=...`` after a parameter upload) and rewrite it."""
        with self._lock:
            for k, v in fields.items():
                if not hasattr(self.meta, k):
                    raise LogFormatError(f"unknown log metadata field {k!r}")
                setattr(self.meta, k, v)
            self._write_meta(complete=self._fh is None)

    def _write_meta(self, complete: bool) -> None:
        write_sidecar(sidecar_path(self.path),
                      self.meta.to_dict([TIME_COLUMN, *self.columns], complete=complete,
                                        n_samples=self._n, t_end=self._t_last))

    @property
    def n_samples(self) -> int:
        """Rows written so far."""
        return self._n

    def flush(self, fsync: bool = True) -> None:
        """Write rows waiting for reordering, push buffered rows to the OS (and the disk)."""
        with self._lock:
            if self._fh is not None:
                self._drain_locked()
                self._fh.flush()
                if fsync:
                    import os

                    os.fsync(self._fh.fileno())

    def close(self) -> None:
        """Flush, fsync and close the CSV, then mark the sidecar complete."""
        with self._lock:
            if self._fh is None:
                return
            import os

            self._drain_locked()
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            self._fh = None
            self._write_meta(complete=True)

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # best effort; never raise from a finaliser
        try:
            if getattr(self, "_fh", None) is not None:
                self._fh.flush()
        except Exception as exc:  # noqa: BLE001
            _log.warning("log writer finaliser: flush failed: %s", exc)


def write_log(path: str | Path, time: np.ndarray, columns: Mapping[str, np.ndarray],
              meta: LogMeta | None = None) -> Path:
    """Write a whole log at once (``columns`` name -> array (N,), NaN = not sampled)."""
    names = list(columns)
    bad = [n for n in names if np.shape(columns[n]) != np.shape(time)]
    if bad:
        raise LogFormatError(f"columns {bad} do not have the length of time ({len(time)})")
    X = np.column_stack([np.asarray(columns[n], dtype=float) for n in names]) if names else \
        np.zeros((len(time), 0))
    with LogWriter(path, names, meta) as w:
        if len(time):
            w.append_rows(np.asarray(time, dtype=float), X)
    return Path(path)
