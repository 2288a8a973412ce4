"""Align samples of several log blocks on the Crazyflie timestamp.

Each log packet carries a 24-bit millisecond timestamp (wraps after ~4.66 h). Blocks with the same
period started at different times arrive with a constant phase offset of a few ms. The aligner merges
one sample of every block whose timestamps lie within ``tolerance_s`` (default half a period) into
one frame, emits it when complete, and drops incomplete frames that fall too far behind.
Pure logic with no threads: the caller serialises calls (cflib delivers all log data on one thread).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

WRAP_MS = 1 << 24


class TimestampUnwrapper:
    """24-bit firmware ms timestamps -> monotonically increasing seconds."""

    def __init__(self) -> None:
        self._epoch = 0
        self._last: int | None = None

    def __call__(self, ts_ms: int) -> float:
        ts = int(ts_ms) % WRAP_MS
        if self._last is not None and ts < self._last - WRAP_MS // 2:
            self._epoch += WRAP_MS
        self._last = ts
        return (self._epoch + ts) / 1000.0


@dataclass
class _Partial:
    t_ref: float
    parts: dict[int, tuple[float, Mapping[str, float]]] = field(default_factory=dict)


class BlockAligner:
    """Merge per-block samples into frames.

    Args:
        n_blocks: number of blocks (block indices 0..n_blocks-1).
        tolerance_s: maximum timestamp difference inside one frame [s].
        horizon_s: incomplete frames older than newest - horizon_s are dropped [s].
    """

    def __init__(self, n_blocks: int, tolerance_s: float, horizon_s: float) -> None:
        self.n_blocks = n_blocks
        self.tolerance_s = tolerance_s
        self.horizon_s = horizon_s
        self._pending: list[_Partial] = []
        self.dropped = 0
        self.max_skew_s = 0.0

    def push(self, block: int, t: float, values: Mapping[str, float]) -> tuple[float, dict[str, float]] | None:
        """Add one block sample at CF time ``t`` [s]; returns ``(t_frame, merged)`` when complete.

        ``t_frame`` is the newest timestamp in the frame.
        """
        if self.n_blocks == 1:
            return t, dict(values)
        target = None
        for p in self._pending:
            if block not in p.parts and abs(t - p.t_ref) <= self.tolerance_s:
                target = p
                break
        if target is None:
            target = _Partial(t_ref=t)
            self._pending.append(target)
        target.parts[block] = (t, values)
        # drop stale partial frames
        keep = []
        for p in self._pending:
            if p is not target and p.t_ref < t - self.horizon_s:
                self.dropped += 1
            else:
                keep.append(p)
        self._pending = keep
        if len(target.parts) < self.n_blocks:
            return None
        self._pending.remove(target)
        # frames older than a completed one can no longer complete in order: drop them
        older = [p for p in self._pending if p.t_ref < target.t_ref]
        self.dropped += len(older)
        self._pending = [p for p in self._pending if p.t_ref >= target.t_ref]
        ts = [tt for tt, _ in target.parts.values()]
        self.max_skew_s = max(self.max_skew_s, max(ts) - min(ts))
        merged: dict[str, float] = {}
        for _, vals in target.parts.values():
            merged.update(vals)
        return max(ts), merged
