"""Link fault injection, per instance and changeable at run time.

``loss_in``/``loss_out``: probability that a datagram from/to the client is dropped;
``latency_ms`` + uniform ``jitter_ms``: delay of every outgoing datagram (replies and log data;
the round trip grows by the same amount); ``dup_in``/``dup_out``: probability that a datagram is
processed/sent twice; ``silent_until``: wall time until which the link is dead in both directions
(:meth:`Faults.go_silent`). Null/scan probes are subject to the same faults. Seeded.
"""
from __future__ import annotations

import heapq
import math
import random
import time
from dataclasses import dataclass, fields

from cfindi.errors import ConfigError


@dataclass
class FaultConfig:
    """Fault settings; probabilities in [0, 1], times in ms."""

    loss_in: float = 0.0
    loss_out: float = 0.0
    latency_ms: float = 0.0
    jitter_ms: float = 0.0
    dup_in: float = 0.0
    dup_out: float = 0.0

    def validate(self) -> FaultConfig:
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, (int, float)) or math.isnan(v) or v < 0:
                raise ConfigError(f"fault {f.name}={v!r} must be a number >= 0")
            if f.name.startswith(("loss", "dup")) and v > 1:
                raise ConfigError(f"fault {f.name}={v} is a probability (0..1)")
        return self


class Faults:
    """Applies a :class:`FaultConfig`; owns the delay queue of outgoing datagrams."""

    def __init__(self, config: FaultConfig | None = None, seed: int = 0) -> None:
        self.config = (config or FaultConfig()).validate()
        self._rng = random.Random(seed ^ 0x5EED)
        self._queue: list[tuple[float, int, bytes, tuple]] = []
        self._seq = 0
        self.silent_until = 0.0
        self.dropped_in = self.dropped_out = 0

    def update(self, **changes: float) -> None:
        """Change fault settings at run time (unknown names raise ConfigError)."""
        names = {f.name for f in fields(FaultConfig)}
        bad = set(changes) - names
        if bad:
            raise ConfigError(f"unknown fault option(s) {sorted(bad)}")
        cfg = FaultConfig(**{**{n: getattr(self.config, n) for n in names}, **changes})
        self.config = cfg.validate()

    def go_silent(self, duration_s: float) -> None:
        """Drop everything in both directions for ``duration_s`` of wall time from now."""
        self.silent_until = time.perf_counter() + max(0.0, float(duration_s))

    @property
    def active(self) -> bool:
        c = self.config
        return bool(c.loss_in or c.loss_out or c.latency_ms or c.jitter_ms or c.dup_in
                    or c.dup_out or self.silent_until or self._queue)

    def incoming(self, now: float) -> int:
        """How many times to process a received datagram (0 = dropped)."""
        if now < self.silent_until or self._rng.random() < self.config.loss_in:
            self.dropped_in += 1
            return 0
        return 2 if self._rng.random() < self.config.dup_in else 1

    def outgoing(self, now: float, datagram: bytes, addr: tuple) -> list[bytes]:
        """Datagrams to send now; delayed ones are queued and come back from :meth:`release`."""
        c = self.config
        if now < self.silent_until or self._rng.random() < c.loss_out:
            self.dropped_out += 1
            return []
        copies = 2 if self._rng.random() < c.dup_out else 1
        if c.latency_ms <= 0 and c.jitter_ms <= 0:
            return [datagram] * copies
        for _ in range(copies):
            delay = (c.latency_ms + self._rng.uniform(0.0, c.jitter_ms)) * 1e-3
            self._seq += 1
            heapq.heappush(self._queue, (now + delay, self._seq, datagram, addr))
        return []

    def release(self, now: float) -> list[tuple[bytes, tuple]]:
        """Delayed datagrams whose time has come (jitter may reorder them, as on a radio)."""
        out = []
        while self._queue and self._queue[0][0] <= now:
            _, _, d, a = heapq.heappop(self._queue)
            out.append((d, a))
        return out

    def next_release(self) -> float:
        return self._queue[0][0] if self._queue else math.inf
