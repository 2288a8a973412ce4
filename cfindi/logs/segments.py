"""Contiguous segments of a flight log: the estimators never filter or differentiate across a gap.

Real logs lose records: the µSD deck drops runs of 5-7 records (10-14 ms at 500 Hz) when its
buffer overflows, the radio loses packets, and cfclient writes one file per log block. A *gap*
is a step between two consecutive samples of a column longer than ``gap_factor`` times that
column's median sample spacing; the gaps of all columns are merged. Between gaps the columns are
resampled on a uniform grid at the analysis rate (linear interpolation over at most
``gap_factor`` spacings); every segment is then processed on its own.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from cfindi.errors import LogFormatError
from cfindi.logs.flightlog import FlightLog

#: a step longer than this many median sample spacings is a gap
GAP_FACTOR = 1.5


@dataclass(frozen=True)
class Gap:
    """A hole in the log: last sample before at ``t0`` [s], first after at ``t1`` [s]."""

    t0: float
    t1: float
    columns: tuple[str, ...]
    period_s: float          #: median sample spacing of the (densest) gapped column [s]

    @property
    def duration(self) -> float:
        """Time without samples [s] (t1 − t0 minus one period)."""
        return max(0.0, self.t1 - self.t0 - self.period_s)

    @property
    def missing(self) -> int:
        """Number of missing sample periods."""
        return max(1, int(round((self.t1 - self.t0) / self.period_s)) - 1)

    def to_dict(self) -> dict:
        return {"t0": self.t0, "t1": self.t1, "duration_s": self.duration,
                "missing_periods": self.missing, "columns": list(self.columns)}


@dataclass
class Segmented:
    """Uniformly resampled contiguous pieces of some columns of a log."""

    names: tuple[str, ...]
    rate_hz: float
    rate_source: str
    segments: list[tuple[np.ndarray, np.ndarray]]    #: (t (M,), X (M, len(names)))
    gaps: list[Gap]
    span: tuple[float, float]
    short_dropped_s: float = 0.0                     #: time in segments too short to use [s]
    notes: list[str] = field(default_factory=list)

    @property
    def duration(self) -> float:
        """Time covered by the kept segments [s]."""
        return float(sum(t[-1] - t[0] for t, _ in self.segments if t.size > 1))

    def report(self) -> dict:
        """JSON-ready gap report (counts, durations)."""
        lost = float(sum(g.duration for g in self.gaps))
        # gaps only in reconstructed columns (derived.*): rows the reconstruction could not
        # invert (a motor at 0 or at the 65535 cap), not records missing from the file
        derived = [g for g in self.gaps if all(c.startswith("derived.") for c in g.columns)]
        return {"n_gaps": len(self.gaps), "gap_time_s": lost,
                "n_dropped_record_runs": len(self.gaps) - len(derived),
                "dropped_records": int(sum(g.missing for g in self.gaps if g not in derived)),
                "n_not_invertible_runs": len(derived),
                "not_invertible_s": float(sum(g.duration for g in derived)),
                "missing_periods": int(sum(g.missing for g in self.gaps)),
                "longest_gap_s": max((g.duration for g in self.gaps), default=0.0),
                "n_segments": len(self.segments), "segment_time_s": self.duration,
                "short_segments_dropped_s": self.short_dropped_s,
                "rate_hz": self.rate_hz, "rate_source": self.rate_source,
                "gaps": [g.to_dict() for g in self.gaps[:50]]}

    def summary(self) -> str:
        """One line for the text output."""
        r = self.report()
        return (f"{r['n_gaps']} gaps ({r['missing_periods']} missing periods, "
                f"{r['gap_time_s'] * 1e3:.0f} ms) -> {r['n_segments']} segments, "
                f"{r['segment_time_s']:.1f} s analysed at {self.rate_hz:g} Hz "
                f"({self.rate_source})")


def column_period(log: FlightLog, name: str) -> float:
    """Median sample spacing [s] of one column (its NaN rows are 'not sampled')."""
    tt, _ = log.series(name)
    if tt.size < 2:
        raise LogFormatError(f"{log.path or 'flight log'}: column {name!r} has fewer than 2 "
                             f"samples")
    return float(np.median(np.diff(tt)))


def densest_rate(log: FlightLog, names: Sequence[str]) -> float:
    """Sample rate [Hz] of the most densely sampled of ``names``."""
    return 1.0 / min(column_period(log, n) for n in names)


def find_gaps(log: FlightLog, names: Sequence[str], gap_factor: float = GAP_FACTOR) -> list[Gap]:
    """Merged gaps of the columns ``names`` (see module docstring), sorted by time."""
    raw: list[tuple[float, float, str, float]] = []
    for n in names:
        tt, _ = log.series(n)
        if tt.size < 2:
            continue
        d = np.diff(tt)
        med = float(np.median(d))
        for k in np.flatnonzero(d > gap_factor * med):
            raw.append((float(tt[k]), float(tt[k + 1]), n, med))
    raw.sort()
    out: list[Gap] = []
    for a, b, n, med in raw:
        if out and a < out[-1].t1:
            g = out[-1]
            out[-1] = Gap(min(g.t0, a), max(g.t1, b), tuple(dict.fromkeys(g.columns + (n,))),
                          min(g.period_s, med))
        else:
            out.append(Gap(a, b, (n,), med))
    return out


def segment_log(log: FlightLog, names: Sequence[str], rate_hz: float | None = None,
                t_span: tuple[float, float] | None = None, *, min_s: float = 0.0,
                gap_factor: float = GAP_FACTOR) -> Segmented:
    """Split the common span of ``names`` at gaps and resample each piece at ``rate_hz``
    (default: the densest column's rate). Pieces shorter than ``min_s`` [s] are dropped and
    counted. Raises LogFormatError for missing/empty columns, inf values or no overlap."""
    names = tuple(names)
    log.require(names)
    ser = {n: log.series(n) for n in names}
    for n, (tt, vv) in ser.items():
        if tt.size < 2:
            raise LogFormatError(f"{log.path or 'flight log'}: column {n!r} has fewer than 2 "
                                 f"samples")
        if not np.all(np.isfinite(vv)):
            k = int(np.flatnonzero(~np.isfinite(vv))[0])
            raise LogFormatError(f"{log.path or 'flight log'}: column {n!r} holds inf at "
                                 f"t = {tt[k]:.3f} s")
    if rate_hz:
        rate, src = float(rate_hz), "given"
    elif log.meta.rate_hz:
        rate, src = float(log.meta.rate_hz), "the log's nominal rate"
    else:
        rate = densest_rate(log, names)
        src = "the densest column's median sample spacing"
    if not (np.isfinite(rate) and rate > 0):
        raise LogFormatError(f"{log.path or 'flight log'}: cannot determine the sample rate")
    t0 = max(tt[0] for tt, _ in ser.values())
    t1 = min(tt[-1] for tt, _ in ser.values())
    if t_span is not None:
        t0, t1 = max(t0, t_span[0]), min(t1, t_span[1])
    if t1 <= t0:
        raise LogFormatError(f"{log.path or 'flight log'}: the columns {list(names)} do not "
                             f"overlap in time (or the --t0/--t1 window is empty)")
    gaps = [g for g in find_gaps(log, names, gap_factor) if g.t1 > t0 and g.t0 < t1]
    bounds, a = [], t0
    for g in gaps:
        bounds.append((a, min(g.t0, t1)))
        a = max(g.t1, t0)
    bounds.append((a, t1))
    segs, short = [], 0.0
    for a, b in bounds:
        if b - a < max(min_s, 2.0 / rate):
            short += max(0.0, b - a)
            continue
        n = int(np.floor((b - a) * rate + 1e-9)) + 1
        t = np.minimum(a + np.arange(n) / rate, b)   # never past the segment's last sample
        X = np.column_stack([np.interp(t, *ser[nm]) for nm in names])
        segs.append((t, X))
    return Segmented(names, rate, src, segs, gaps, (float(t0), float(t1)), short)
