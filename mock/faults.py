"""Link fault injection, per instance and changeable at run time.

``loss_in``/``loss_out``: probability that a datagram from/to the client is dropped;
``latency_ms`` + uniform ``jitter_ms``: delay of every outgoing datagram (replies and log data;
the round trip grows by the same amount); ``dup_in``/``dup_out``: probability that a datagram is
processed/sent twice; ``silent_until``: wall time until which the link is dead in both directions
(:meth:`Faults.go_silent`). Null/scan probes are subject to the same faults. Seeded.

``link``: how the loss and latency figures act. ``"raw"``: on single UDP datagrams (a stress
test: cflib never resends over UDP, so one lost handshake packet stalls the connection);
``"radio"``: through :class:`cfindi.mock.radio.RadioLink`, where ``loss_in``/``loss_out`` are the
packet error rates of the uplink packet and of its ack per radio attempt (retried, so they
become latency), ``latency_ms``/``jitter_ms`` are added per delivered packet, and one radio's
packet budget applies; ``dup_*`` do not apply (safelink discards duplicates on board).
"""
from __future__ import annotations

import heapq
import math
import random
import time
from dataclasses import dataclass, fields

from cfindi.errors import ConfigError
from cfindi.mock.radio import RadioLink, SharedRadio


LINK_MODELS = ("raw", "radio")


@dataclass
class FaultConfig:
    """Fault settings; probabilities in [0, 1], times in ms."""

    loss_in: float = 0.0
    loss_out: float = 0.0
    latency_ms: float = 0.0
    jitter_ms: float = 0.0
    dup_in: float = 0.0
    dup_out: float = 0.0
    link: str = "raw"  #: "raw" (datagram faults) or "radio" (:mod:`cfindi.mock.radio`)

    def validate(self) -> FaultConfig:
        if self.link not in LINK_MODELS:
            raise ConfigError(f"link model {self.link!r}: use one of {', '.join(LINK_MODELS)}")
        for f in fields(self):
            if f.name == "link":
                continue
            v = getattr(self, f.name)
            if not isinstance(v, (int, float)) or math.isnan(v) or v < 0:
                raise ConfigError(f"fault {f.name}={v!r} must be a number >= 0")
            if f.name.startswith(("loss", "dup")) and v > 1:
                raise ConfigError(f"fault {f.name}={v} is a probability (0..1)")
        return self


class Faults:
    """Applies a :class:`FaultConfig`; owns the delay queue of outgoing datagrams."""

    def __init__(self, config: FaultConfig | None = None, seed: int = 0,
                 shared_radio: SharedRadio | None = None) -> None:
        self.config = (config or FaultConfig()).validate()
        #: the Crazyradio this vehicle shares with others (its link is then always "radio")
        self.shared_radio = shared_radio
        self._rng = random.Random(seed ^ 0x5EED)
        self._queue: list[tuple[float, int, bytes, tuple]] = []
        self._seq = 0
        self.silent_until = 0.0
        self.dropped_in = self.dropped_out = 0
        self._seed = seed
        self.radio: RadioLink | None = None
        self._radio_up: list[tuple[bytes, tuple, float]] = []
        self._apply_link()

    def _apply_link(self) -> None:
        c = self.config
        if c.link != "radio" and self.shared_radio is None:
            self.radio = None
            return
        if self.radio is None:
            self.radio = RadioLink(seed=self._seed, shared=self.shared_radio)
        self.radio.configure(c.loss_in, c.loss_out, c.latency_ms * 1e-3, c.jitter_ms * 1e-3)

    def update(self, **changes: float) -> None:
        """Change fault settings at run time (unknown names raise ConfigError)."""
        names = {f.name for f in fields(FaultConfig)}
        bad = set(changes) - names
        if bad:
            raise ConfigError(f"unknown fault option(s) {sorted(bad)}")
        cfg = FaultConfig(**{**{n: getattr(self.config, n) for n in names}, **changes})
        self.config = cfg.validate()
        self._apply_link()

    def go_silent(self, duration_s: float) -> None:
        """Drop everything in both directions for ``duration_s`` of wall time from now."""
        self.silent_until = time.perf_counter() + max(0.0, float(duration_s))

    @property
    def active(self) -> bool:
        c = self.config
        return bool(c.loss_in or c.loss_out or c.latency_ms or c.jitter_ms or c.dup_in
                    or c.dup_out or self.silent_until or self._queue or self.radio is not None)

    def radio_uplink(self, datagram: bytes, addr: tuple, now: float) -> bool:
        """Radio model: queue a received datagram (True), or False when the link is raw."""
        if self.radio is None:
            return False
        if now < self.silent_until:
            self.dropped_in += 1
        else:
            self.radio.uplink(datagram, addr, now)
        return True

    def take_uplink(self) -> list[tuple[bytes, tuple, float]]:
        """Radio model: datagrams that reached the vehicle (with their arrival time)."""
        out, self._radio_up = self._radio_up, []
        return out

    def incoming(self, now: float) -> int:
        """How many times to process a received datagram (0 = dropped)."""
        if now < self.silent_until or self._rng.random() < self.config.loss_in:
            self.dropped_in += 1
            return 0
        return 2 if self._rng.random() < self.config.dup_in else 1

    def outgoing(self, now: float, datagram: bytes, addr: tuple) -> list[bytes]:
        """Datagrams to send now; delayed ones are queued and come back from :meth:`release`."""
        c = self.config
        if self.radio is not None:
            if now < self.silent_until:
                self.dropped_out += 1
            else:
                self.radio.downlink(datagram, addr, now)
            return []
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
        if self.radio is not None:
            ups, downs = self.radio.run(now)
            self._radio_up += ups
            out += downs
        return out

    def next_release(self) -> float:
        t = self._queue[0][0] if self._queue else math.inf
        return t if self.radio is None else min(t, self.radio.next_event())
