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

**One Crazyradio shared by several Crazyflies** (:class:`SharedRadio`; same dongle, one
channel, different addresses): cflib 0.1.34 opens one ``_SharedRadio`` thread per dongle
(``radiodriver.py`` ``RadioManager``) that serialises the ``send_packet`` calls of every link's
driver thread, each of which waits for its ack before sending again. So the exchanges of all
the links take turns on one radio (round robin among the links that have something to do),
and each vehicle's downlink still rides only on the acks of its own exchanges. Modelled: the
links of one :class:`SharedRadio` share its ``packets_per_s`` exchanges per second (one
exchange lasts ``1 / packets_per_s``); the exchange scheduler runs for all of them at once.
Simplification: the null polls of an idle link between its data exchanges take no airtime.
"""
from __future__ import annotations

import collections
import heapq
import math
import random
import threading

ARC = 3  #: retransmissions after the first attempt (cflib crazyradio.py set_arc(3))
ARD_S = 500e-6  #: retransmit delay with a 32-byte ack payload at 2 Mbit/s [s]
EXCHANGE_S = 1e-3  #: one successful exchange incl. the USB round trip [s] (assumption)
DRIVER_RETRIES = 100  #: cflib radiodriver.py _nr_of_retries (failed exchanges in a row)
RELAX_S = 0.01  #: cflib's poll interval after 10 empty acks [s]
RELAX_AFTER = 10  #: empty acks before cflib relaxes its polling


class RadioLink:
    """Uplink/downlink queues and the exchange scheduler of one radio."""

    def __init__(self, per_up: float = 0.0, per_down: float = 0.0, latency_s: float = 0.0,
                 jitter_s: float = 0.0, seed: int = 0, shared: SharedRadio | None = None) -> None:
        self.shared = shared
        self.per_up, self.per_down = per_up, per_down
        self.latency_s, self.jitter_s = latency_s, jitter_s
        self._rng = random.Random(seed ^ 0x4AD10)
        self._up: collections.deque[tuple[bytes, tuple, float]] = collections.deque()
        self._down: collections.deque[tuple[bytes, tuple, float]] = collections.deque()
        self._out: list[tuple[float, int, str, bytes, tuple]] = []  # delivery heap
        self._seq = 0
        self._t_free = 0.0
        self._empty = 0
        self._fails_in_row = 0
        self.stats = {"exchanges": 0, "attempts": 0, "failed_exchanges": 0,
                      "residual_lost_up": 0, "residual_lost_down": 0, "up": 0, "down": 0}
        if shared is not None:
            shared.attach(self)

    @property
    def exchange_s(self) -> float:
        """Duration of one exchange [s] (shared: the radio's, 1 / its budget)."""
        return EXCHANGE_S if self.shared is None else self.shared.exchange_s

    @property
    def t_free(self) -> float:
        """When the radio can start its next exchange (shared: the one radio's)."""
        return self._t_free if self.shared is None else self.shared.t_free

    @t_free.setter
    def t_free(self, t: float) -> None:
        if self.shared is None:
            self._t_free = t
        else:
            self.shared.t_free = t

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
        return min(RELAX_AFTER, int((t - self.t_free) / self.exchange_s))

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
        t_r = self.t_free + max(0, RELAX_AFTER - self._empty) * self.exchange_s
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
                t += self.exchange_s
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
        self.t_free = t + self.exchange_s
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
        if self.shared is not None:
            with self.shared.lock:
                self.shared.schedule(now)
                return self._due(now)
        while True:
            t0 = self._poll_time()
            if t0 > now:
                break
            self._exchange(t0)
        return self._due(now)

    def _due(self, now: float) -> tuple[list, list]:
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


class SharedRadio:
    """One Crazyradio whose ``packets_per_s`` exchanges per second are shared by the
    :class:`RadioLink` s created with ``shared=`` it (thread-safe: each mock's loop thread runs
    the scheduler for all of them)."""

    def __init__(self, packets_per_s: float) -> None:
        self.set_budget(packets_per_s)
        self.t_free = 0.0
        self.lock = threading.Lock()
        self.links: list[RadioLink] = []
        self._next = 0  # round robin among links ready at the same time

    def set_budget(self, packets_per_s: float) -> None:
        """Exchanges per second of the whole radio (may change while running)."""
        if not (math.isfinite(packets_per_s) and packets_per_s > 0):
            from cfindi.errors import ConfigError

            raise ConfigError(f"radio budget must be > 0 packets/s, got {packets_per_s!r}")
        self.packets_per_s = float(packets_per_s)
        self.exchange_s = 1.0 / self.packets_per_s

    def attach(self, link: RadioLink) -> None:
        with self.lock:
            self.links.append(link)

    def schedule(self, now: float) -> None:
        """Run every exchange of every link that starts by ``now`` (caller holds ``lock``): the
        link whose next exchange is due first goes next, ties in turn."""
        n = len(self.links)
        while n:
            best, t_best = -1, math.inf
            for k in range(n):
                i = (self._next + k) % n
                t = self.links[i]._poll_time()
                if t < t_best:
                    best, t_best = i, t
            if t_best > now:
                return
            self.links[best]._exchange(t_best)
            self._next = (best + 1) % n
