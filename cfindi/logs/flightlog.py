"""In-memory flight log: a time vector [s] and columns named as the firmware names them."""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cfindi.errors import LogFormatError
from cfindi.logs.meta import LogMeta


@dataclass
class FlightLog:
    """A flight log as read from any supported file.

    ``time`` is in seconds, strictly increasing, shape (N,). ``columns`` maps a firmware variable
    name (e.g. ``"gyro.x"``) to a float64 array of shape (N,); NaN marks a row in which the variable
    was not sampled (several log blocks at different rates share one CSV). Values are in the units
    of ``meta.units`` (the firmware's own units and frames; convert with :mod:`cfindi.frames`).
    """

    time: np.ndarray
    columns: dict[str, np.ndarray]
    meta: LogMeta = field(default_factory=LogMeta)
    path: Path | None = None
    #: "cfindi" | "cfclient" | "usdlog"
    kind: str = "cfindi"
    #: True if the file ended in a partial row (process killed while writing) or lacked a sidecar
    #: marked complete.
    truncated: bool = False

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=float)
        for k, v in self.columns.items():
            v = np.asarray(v, dtype=float)
            if v.shape != self.time.shape:
                raise LogFormatError(f"column {k!r} has {v.shape[0] if v.ndim else 0} rows, "
                                     f"time has {self.time.shape[0]}")
            self.columns[k] = v

    # --- access --------------------------------------------------------------------------
    def __len__(self) -> int:
        return int(self.time.shape[0])

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise LogFormatError(f"{self._where()}: column {name!r} missing") from None

    @property
    def names(self) -> list[str]:
        """Column names in file order (without the time column)."""
        return list(self.columns)

    @property
    def duration(self) -> float:
        """Time span of the log [s]."""
        return float(self.time[-1] - self.time[0]) if len(self) > 1 else 0.0

    @property
    def rate_hz(self) -> float:
        """Median sample rate of the rows [Hz] (the sidecar's nominal rate if it has one)."""
        if self.meta.rate_hz:
            return float(self.meta.rate_hz)
        if len(self) < 2:
            return 0.0
        return float(1.0 / np.median(np.diff(self.time)))

    def first_present(self, *candidates: str) -> str | None:
        """The first of ``candidates`` that is a column, or None."""
        for c in candidates:
            if c in self.columns:
                return c
        return None

    def require(self, names: Iterable[str], *, purpose: str = "") -> None:
        """Raise LogFormatError naming every column of ``names`` that is missing or all-NaN."""
        missing = [n for n in names if n not in self.columns]
        empty = [n for n in names if n in self.columns and not np.isfinite(self.columns[n]).any()]
        if missing or empty:
            parts = []
            if missing:
                parts.append("missing columns: " + ", ".join(missing))
            if empty:
                parts.append("columns without a single finite value: " + ", ".join(empty))
            what = f" for {purpose}" if purpose else ""
            raise LogFormatError(f"{self._where()}: cannot use this log{what}; " + "; ".join(parts))

    def series(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(time, values) of one column at the rows where it was sampled (NaN rows dropped)."""
        v = self[name]
        ok = ~np.isnan(v)
        return self.time[ok], v[ok]

    def uniform(self, names: Sequence[str], rate_hz: float | None = None,
                t_span: tuple[float, float] | None = None,
                max_gap: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
        """Resample ``names`` on a uniform grid by linear interpolation.

        Returns ``(t, X)`` with ``t`` shape (M,) [s] and ``X`` shape (M, len(names)). The grid runs
        over the common span of the columns (or ``t_span``) at ``rate_hz`` (default: the log's
        rate). Raises LogFormatError if a column is missing, has < 2 samples, holds inf, or has a
        hole (NaN run) longer than ``max_gap`` times its median sample spacing inside the span.
        """
        t, X, _ = self._uniform(names, rate_hz, t_span, max_gap, 0.0, strict=True)
        return t, X

    def uniform_masked(self, names: Sequence[str], rate_hz: float | None = None,
                       t_span: tuple[float, float] | None = None, max_gap: float = 5.0,
                       guard_s: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Like :meth:`uniform` but tolerates holes (e.g. radio packet loss): returns
        ``(t, X, valid)`` with ``valid`` False inside every hole longer than ``max_gap`` sample
        periods and ``guard_s`` [s] around it (filters and derivatives need that long to
        recover from the interpolated stretch)."""
        return self._uniform(names, rate_hz, t_span, max_gap, guard_s, strict=False)

    def _uniform(self, names: Sequence[str], rate_hz: float | None,
                 t_span: tuple[float, float] | None, max_gap: float, guard_s: float,
                 strict: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self.require(names)
        rate = float(rate_hz or self.rate_hz)
        if not np.isfinite(rate) or rate <= 0:
            raise LogFormatError(f"{self._where()}: cannot determine the sample rate")
        ser = [self.series(n) for n in names]
        for n, (tt, _) in zip(names, ser):
            if tt.size < 2:
                raise LogFormatError(f"{self._where()}: column {n!r} has fewer than 2 samples")
        t0 = max(tt[0] for tt, _ in ser)
        t1 = min(tt[-1] for tt, _ in ser)
        if t_span is not None:
            t0, t1 = max(t0, t_span[0]), min(t1, t_span[1])
        holes: list[tuple[float, float]] = []
        for n, (tt, vv) in zip(names, ser):
            if not np.all(np.isfinite(vv)):
                k = int(np.flatnonzero(~np.isfinite(vv))[0])
                raise LogFormatError(f"{self._where()}: column {n!r} holds inf at "
                                     f"t = {tt[k]:.3f} s")
            gaps = np.diff(tt)
            med = float(np.median(gaps))
            inside = (tt[1:] > t0) & (tt[:-1] < t1)
            big = np.flatnonzero(inside & (gaps > max_gap * med))
            if big.size and strict:
                k = int(big[0])
                raise LogFormatError(
                    f"{self._where()}: column {n!r} has no values (NaN) from t = {tt[k]:.3f} s "
                    f"to {tt[k + 1]:.3f} s ({gaps[k] / med:.0f} sample periods)")
            holes += [(float(tt[k]), float(tt[k + 1])) for k in big]
        if t1 <= t0:
            raise LogFormatError(f"{self._where()}: the columns {list(names)} do not overlap "
                                 f"in time")
        n = int(np.floor((t1 - t0) * rate + 1e-9)) + 1
        t = t0 + np.arange(n) / rate
        X = np.column_stack([np.interp(t, tt, vv) for tt, vv in ser])
        valid = np.ones(n, dtype=bool)
        for a, b in holes:
            valid &= ~((t > a - guard_s) & (t < b + guard_s))
        return t, X, valid

    def slice(self, t0: float, t1: float) -> FlightLog:
        """Rows with ``t0 <= time <= t1`` (same meta)."""
        ok = (self.time >= t0) & (self.time <= t1)
        return FlightLog(self.time[ok], {k: v[ok] for k, v in self.columns.items()}, self.meta,
                         self.path, self.kind, self.truncated)

    def events(self, kind: str | None = None) -> list[dict]:
        """Sidecar events (optionally only those of ``kind``), sorted by time."""
        ev = [e for e in self.meta.events if kind is None or e.get("kind") == kind]
        return sorted(ev, key=lambda e: float(e.get("t", 0.0)))

    def _where(self) -> str:
        return str(self.path) if self.path else "flight log"


def check_time(time: np.ndarray, where: str) -> None:
    """Raise LogFormatError unless ``time`` is finite and strictly increasing."""
    if time.size and not np.all(np.isfinite(time)):
        raise LogFormatError(f"{where}: time column has non-finite values")
    if time.size > 1 and np.any(np.diff(time) <= 0):
        i = int(np.argmax(np.diff(time) <= 0))
        raise LogFormatError(f"{where}: time is not strictly increasing at row {i + 1} "
                             f"({time[i]!r} -> {time[i + 1]!r})")
