"""A Crazyradio-like link between the UDP client and the vehicle: packet errors become latency.

Over the real radio every uplink packet is retransmitted until it is acknowledged and downlink
packets ride on the acks, so a packet error rate (PER) that would break cflib's handshake over
raw UDP (cflib never resends over UDP) costs time instead. Model, per radio *exchange* (one
uplink packet or a null poll, answered by an ack that carries at most one downlink packet):

* an attempt fails when the uplink packet (probability ``per_up``) or its ack (``per_down``) is
  lost; the radio retransmits after ``ARD_S`` up to ``ARC`` times (cflib ``crazyradio.py``
  ``set_arc(3)``, ``set_ard_bytes(32)``: the nRF24's delay for a 32-byte ack payload, 500 µs at
  2 Mbit/s). An exchange whose ``ARC + 1`` attempts all fail is repeated by cflib's radio driver
  with the same packet; after ``DRIVER_RETRIES`` failed exchanges in a row cflib gives up
  ("Too many packets lost", ``radiodriver.py`` ``_nr_of_retries``): the packet counts as
  residual loss. With safelink (cflib's default) duplicates of a retransmitted packet are
  discarded on board, so a retry never processes a packet twice;
* one exchange takes ``EXCHANGE_S`` (one USB write + read of the Crazyradio per packet; a
  modelling assumption of 1 ms, i.e. one radio's budget of 1000 packets/s each way — the
  ground station's planner budgets 500 downlink packets/s for a radio);
* with nothing to send cflib polls with null packets; after 10 empty acks in a row it waits
  ``RELAX_S`` (10 ms) between polls until data arrives (``radiodriver.py``), so downlink
  packets of an idle link wait up to 10 ms. An uplink packet starts the next exchange at once;
* ``latency_s`` + uniform ``jitter_s`` are added to every delivered packet (a slow USB host).

Queues are unbounded (the radio's send queue blocks the sender: nothing is dropped for lack of
room). Time is the server's wall clock (perf_counter seconds). Seeded.
"""
from __future__ import annotations

import collections
import heapq
import math
import random

ARC = 3  #: retransmissions after the first attempt (cflib crazyradio.py set_arc(3))
ARD_S = 500e-6  #: retransmit delay with a 32-byte ack payload at 2 Mbit/s [s]
EXCHANGE_S = 1e-3  #: one successful exchange incl. the USB round trip [s] (assumption)
DRIVER_RETRIES = 100  #: cflib radiodriver.py _nr_of_retries (failed exchanges in a row)
RELAX_S = 0.01  #: cflib's poll interval after 10 empty acks [s]
RELAX_AFTER = 10  #: empty acks before cflib relaxes its polling


class RadioLink:
    """Uplink/downlink queues and the exchange scheduler of one radio."""

    def __init__(self, per_up: float = 0.0, per_down: float = 0.0, latency_s: float = 0.0,
                 jitter_s: float = 0.0, seed: int = 0) -> None:
        self.per_up, self.per_down = per_up, per_down
        self.latency_s, self.jitter_s = latency_s, jitter_s
        self._rng = random.Random(seed ^ 0x4AD10)
        self._up: collections.deque[tuple[bytes, tuple, float]] = collections.deque()
        self._down: collections.deque[tuple[bytes, tuple, float]] = collections.deque()
        self._out: list[tuple[float, int, str, bytes, tuple]] = []  # delivery heap
        self._seq = 0
        self.t_free = 0.0  #: when the radio can start its next exchange
        self._empty = 0
        self._fails_in_row = 0
        self.stats = {"exchanges": 0, "attempts": 0, "failed_exchanges": 0,
                      "residual_lost_up": 0, "residual_lost_down": 0, "up": 0, "down": 0}

    def configure(self, per_up: float, per_down: float, latency_s: float,
                  jitter_s: float) -> None:
        self.per_up, self.per_down = per_up, per_down
        self.latency_s, self.jitter_s = latency_s, jitter_s

    # -- inputs -------------------------------------------------------------------------------
    def uplink(self, datagram: bytes, addr: tuple, now: float) -> None:
        """A datagram from the client enters the radio's send queue."""
        self._up.append((datagram, addr, now))

    def downlink(self, datagram: bytes, addr: tuple, now: float) -> None:
        """A datagram from the vehicle waits for the next ack."""
        self._down.append((datagram, addr, now))

    # -- scheduling -----------------------------------------------------------------------------
    def _idle_polls(self, t: float) -> int:
        """Empty null-packet polls cflib made between ``t_free`` and ``t`` (before relaxing)."""
        if t <= self.t_free or self._empty >= RELAX_AFTER:
            return 0
        return min(RELAX_AFTER, int((t - self.t_free) / EXCHANGE_S))

    def _poll_time(self) -> float:
        """Earliest start of the next exchange given what is queued (inf: nothing to do)."""
        if self._up:  # cflib's driver wakes at once for an uplink packet
            return max(self.t_free, self._up[0][2])
        if not self._down:
            return math.inf
        t_q = self._down[0][2]
        empty = self._empty + self._idle_polls(t_q)
        if empty < RELAX_AFTER:
            return max(self.t_free, t_q)
        # relaxed: polls every RELAX_S from when the 10th empty ack came back
        t_r = self.t_free + max(0, RELAX_AFTER - self._empty) * EXCHANGE_S
        if t_q <= t_r:
            return t_r
        return t_r + math.ceil((t_q - t_r) / RELAX_S - 1e-9) * RELAX_S

    def _deliver(self, t: float, kind: str, datagram: bytes, addr: tuple) -> None:
        t += self.latency_s + (self._rng.uniform(0.0, self.jitter_s) if self.jitter_s else 0.0)
        self._seq += 1
        heapq.heappush(self._out, (t, self._seq, kind, datagram, addr))

    def _exchange(self, t0: float) -> None:
        self._empty = min(RELAX_AFTER, self._empty + self._idle_polls(t0))
        # only what was queued when the exchange starts rides on it
        up = self._up.popleft() if self._up and self._up[0][2] <= t0 else None
        down = self._down.popleft() if self._down and self._down[0][2] <= t0 else None
        t = t0
        for _ in range(ARC + 1):
            self.stats["attempts"] += 1
            up_ok = self._rng.random() >= self.per_up
            ack_ok = up_ok and self._rng.random() >= self.per_down
            if ack_ok:
                t += EXCHANGE_S
                self.stats["exchanges"] += 1
                self._fails_in_row = 0
                if up is not None:
                    self._deliver(t, "up", up[0], up[1])
                    self.stats["up"] += 1
                if down is not None:
                    self._deliver(t, "down", down[0], down[1])
                    self.stats["down"] += 1
                    self._empty = 0
                else:
                    self._empty += 1
                self.t_free = t
                return
            t += ARD_S
        self.stats["failed_exchanges"] += 1  # cflib repeats the exchange with the same packets
        self._fails_in_row += 1
        self.t_free = t + EXCHANGE_S
        if self._fails_in_row >= DRIVER_RETRIES:  # cflib: "Too many packets lost"
            self._fails_in_row = 0
            self.stats["residual_lost_up"] += up is not None
            self.stats["residual_lost_down"] += down is not None
            return
        if down is not None:
            self._down.appendleft(down)
        if up is not None:
            self._up.appendleft(up)

    def run(self, now: float) -> tuple[list[tuple[bytes, tuple, float]], list[tuple[bytes, tuple]]]:
        """Run every exchange that starts by ``now``; returns (uplink datagrams for the vehicle
        with their delivery time, downlink datagrams for the client) due by ``now``."""
        while True:
            t0 = self._poll_time()
            if t0 > now:
                break
            self._exchange(t0)
        ups, downs = [], []
        while self._out and self._out[0][0] <= now:
            t, _, kind, d, a = heapq.heappop(self._out)
            if kind == "up":
                ups.append((d, a, t))
            else:
                downs.append((d, a))
        return ups, downs

    def next_event(self) -> float:
        """Wall time of the next exchange start or delivery (inf: idle)."""
        return min(self._poll_time(), self._out[0][0] if self._out else math.inf)
