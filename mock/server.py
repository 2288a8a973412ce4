"""UDP server and event loop of one simulated Crazyflie.

One loop thread owns the simulation, the log scheduler and the replies, so no state is shared
between threads without the loop: other threads talk to it through :meth:`MockServer.call`.
A receiver thread only moves arriving datagrams from the socket into a queue (so a burst never
overflows the socket buffer while the loop is busy) and wakes the loop.
Replies go out with ``sendto`` on the bound socket (cflib's connected socket filters on the
source address). The simulation advances in 1 kHz steps up to the clock's target; between
steps the socket is polled, so a request waits at most one step (~tens of µs).
"""
from __future__ import annotations

import collections
import concurrent.futures
import heapq
import itertools
import math
import os
import select
import socket
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

from cfindi import lockstep_wire as lw
from cfindi.errors import LinkError
from cfindi.mock import crtp
from cfindi.mock.clock import SimClock
from cfindi.mock.faults import Faults

CLIENT_TIMEOUT_S = 1.0  #: fw RADIO_ACTIVITY_TIMEOUT_MS: client gone after 1 s of silence
#: requested socket buffers [bytes] (Linux caps them at net.core.rmem_max/wmem_max and doubles
#: them for bookkeeping): a back-to-back burst of 5000 CRTP datagrams (≈ 1 KiB of kernel memory
#: each) must fit while the loop thread is busy with a simulation chunk
SOCKET_BUFFER_BYTES = 8 << 20
TICK_S = 0.005  #: wall time between loop wake-ups when nothing else is due (chunk size)
POLL_EVERY = 8  #: steps between socket polls while catching up


class _Reply:
    """``out(port, ch, payload)`` answering the sender of one request (from the bound socket);
    ``out.later(delay_s, port, ch, payload)`` answers it after a delay."""

    __slots__ = ("server", "addr")

    def __init__(self, server: MockServer, addr: tuple) -> None:
        self.server, self.addr = server, addr

    def __call__(self, port: int, ch: int, payload: bytes) -> None:
        self.server._send(bytes((crtp.header(port, ch),)) + payload[:crtp.MAX_PAYLOAD], self.addr)

    def later(self, delay_s: float, port: int, ch: int, payload: bytes) -> None:
        self.server.send_later(delay_s, bytes((crtp.header(port, ch),))
                               + payload[:crtp.MAX_PAYLOAD], self.addr)


class MockServer:
    """Binds ``host:port`` (port 0 = ephemeral) and runs ``core`` (a :class:`cfindi.mock.core.Core`)."""

    def __init__(self, core: Any, host: str = "127.0.0.1", port: int = 19850,
                 clock: SimClock | None = None, faults: Faults | None = None) -> None:
        self.core = core
        self.clock = clock or SimClock("realtime")
        self.faults = faults or Faults()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except (OSError, OverflowError) as exc:  # OverflowError: port outside 0..65535
            self.sock.close()
            raise LinkError(f"cannot bind udp://{host}:{port}: {exc}") from exc
        for opt in (socket.SO_RCVBUF, socket.SO_SNDBUF):
            try:
                self.sock.setsockopt(socket.SOL_SOCKET, opt, SOCKET_BUFFER_BYTES)
            except OSError:  # pragma: no cover - the default buffer then
                pass
        self.sock.setblocking(False)
        self.host, self.port = self.sock.getsockname()[:2]
        #: datagrams read by the receiver thread, with their arrival time (perf_counter)
        self._rxq: collections.deque[tuple[bytes, tuple, float]] = collections.deque()
        self._rx_thread: threading.Thread | None = None
        self._rx_lock = threading.Lock()
        self.client: tuple | None = None
        self.last_rx = 0.0
        self.rx_count = 0
        self.tx_count = 0
        self.tx_dropped = 0  #: datagrams the OS refused (send buffer full / unreachable)
        self.errors: list[str] = []  # handler exceptions (never propagate; tests assert empty)
        self.error_count = 0
        self._calls: list[tuple[Callable[[], Any], concurrent.futures.Future]] = []
        self._calls_lock = threading.Lock()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._waiters: list[tuple[int, concurrent.futures.Future]] = []
        self.cpu_time = 0.0
        #: when not None: (block id, log timestamp [ms], CLOCK_MONOTONIC before sendto [s]) of
        #: each log packet — the vehicle side of a timing analysis (:meth:`record_log_sends`)
        self.log_sends: collections.deque[tuple[int, int, float]] | None = None
        self._later: list[tuple[float, int, bytes, tuple]] = []
        self._later_seq = itertools.count()
        self._ls_addr: tuple | None = None  #: lockstep: who acknowledges the periods
        core.attach(self)

    # -- public API (any thread) ------------------------------------------------------------
    @property
    def uri(self) -> str:
        return f"udp://{self.host}:{self.port}"

    def start(self) -> MockServer:
        if self._thread is None:
            self.clock.restart()
            self._thread = threading.Thread(target=self._run, name=f"mock-{self.port}",
                                            daemon=True)
            self._rx_thread = threading.Thread(target=self._rx_loop, name=f"mock-rx-{self.port}",
                                               daemon=True)
            self._rx_thread.start()
            self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._wake()
        for t in (self._thread, self._rx_thread):
            if t is not None:
                t.join(timeout)
        self._thread = self._rx_thread = None
        for s in (self.sock, self._wake_r, self._wake_w):
            try:
                s.close()
            except OSError:
                pass

    def call(self, fn: Callable[[], Any], timeout: float = 10.0) -> Any:
        """Run ``fn()`` on the loop thread and return its result (re-raises its exception)."""
        if threading.current_thread() is self._thread or self._thread is None:
            return fn()
        fut: concurrent.futures.Future = concurrent.futures.Future()
        with self._calls_lock:
            self._calls.append((fn, fut))
        self._wake()
        return fut.result(timeout)

    def advance(self, seconds: float, timeout: float = 60.0) -> None:
        """Stepped clock: run ``seconds`` of simulation (packets are served meanwhile)."""
        n = int(round(seconds / 1e-3))
        if self._thread is None:  # not serving: step synchronously (no packets to serve)
            for _ in range(n):
                self.core.step()
                self.clock.steps += 1
                self._emit_logs()
            return
        fut: concurrent.futures.Future = concurrent.futures.Future()

        def _arm() -> None:
            self.clock.target_steps = max(self.clock.target_steps, self.clock.steps) + n
            self._waiters.append((self.clock.target_steps, fut))

        self.call(_arm)
        fut.result(timeout)

    # -- loop -------------------------------------------------------------------------------
    def _wake(self) -> None:
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass

    def _run(self) -> None:
        cpu0 = time.thread_time()
        clock = self.clock
        while not self._stop.is_set():
            now = time.perf_counter()
            self._poll(now)
            n = clock.pending(now)
            if n:
                chunk = min(n, 50 if math.isinf(clock.factor) else n)
                for i in range(chunk):
                    try:
                        self.core.step()
                    except Exception:  # noqa: BLE001 - keep serving the link; record it
                        self._record(traceback.format_exc(limit=4))
                    clock.steps += 1
                    edge = self._ls_addr is not None and clock.steps == clock.target_steps
                    if edge:  # lockstep: BEGIN, this instant's log data, END (docs/lockstep.md)
                        self._ls_send(lw.BEGIN)
                    self._emit_logs()
                    if edge:
                        self._ls_send(lw.END)
                    if i % POLL_EVERY == POLL_EVERY - 1:
                        self._poll(time.perf_counter())
                self._resolve_waiters()
            now = time.perf_counter()
            if self.client is not None and now - self.last_rx > CLIENT_TIMEOUT_S:
                self.client = None
                self._guard(self.core.client_lost)
            # sleep a whole tick (the simulation catches up in one chunk), but wake for the
            # next log sample, a delayed datagram, or at once in max/stepped-busy modes
            timeout = min(TICK_S, clock.wall_until_ms(self.core.logs.next_due_ms, now),
                          max(0.0, self.faults.next_release() - now),
                          max(0.0, self._later[0][0] - now) if self._later else TICK_S)
            if clock.wall_until_next(now) == 0.0 and clock.pending(now):
                timeout = 0.0
            if timeout > 0:
                try:  # the receiver thread wakes the loop when datagrams arrive
                    select.select([self._wake_r], [], [], timeout)
                except (OSError, ValueError):
                    break
            self.cpu_time = time.thread_time() - cpu0

    def _resolve_waiters(self) -> None:
        if self._waiters:
            keep = []
            for target, fut in self._waiters:
                if self.clock.steps >= target:
                    fut.set_result(None)
                else:
                    keep.append((target, fut))
            self._waiters = keep

    def _poll(self, now: float) -> None:
        try:
            while self._wake_r.recv(64):
                pass
        except (BlockingIOError, OSError):
            pass
        if self._calls:
            with self._calls_lock:
                calls, self._calls = self._calls, []
            for fn, fut in calls:
                try:
                    fut.set_result(fn())
                except BaseException as exc:  # noqa: BLE001 - handed to the caller
                    fut.set_exception(exc)
        for datagram, addr in self.faults.release(now):
            self._sendto(datagram, addr)
        for datagram, addr, t_rx in self.faults.take_uplink():
            self._process(datagram, addr, t_rx)
        while self._later and self._later[0][0] <= now:
            _, _, datagram, addr = heapq.heappop(self._later)
            self._send(datagram, addr)
        # what is already in the socket is served at this poll, as without the receiver thread
        # (stepped tests rely on it); the thread only keeps the buffer empty in between
        self._read_socket(self._rxq)
        q = self._rxq
        for _ in range(len(q)):  # what has arrived so far; later ones at the next poll
            datagram, addr, t_rx = q.popleft()
            self._receive(datagram, addr, t_rx)
        if self.faults.radio is not None:  # exchanges for what just arrived
            for datagram, addr in self.faults.release(time.perf_counter()):
                self._sendto(datagram, addr)
            for datagram, addr, t_rx in self.faults.take_uplink():
                self._process(datagram, addr, t_rx)

    def _read_socket(self, q: collections.deque) -> int:
        """Move every datagram waiting in the socket to ``q``; returns how many. Both threads
        read: the lock keeps each recv + append atomic, so arrival order is kept."""
        with self._rx_lock:
            return self._read_socket_locked(q)

    def _read_socket_locked(self, q: collections.deque) -> int:
        n = 0
        while True:
            try:
                datagram, addr = self.sock.recvfrom(64)
            except (BlockingIOError, InterruptedError):
                return n
            except ConnectionResetError:  # Windows: ICMP from a closed client (Pitfall 12)
                continue
            except OSError:
                return n
            q.append((datagram, addr, time.perf_counter()))
            n += 1

    def _rx_loop(self) -> None:
        """Receiver thread: empties the socket as datagrams arrive (the loop thread may be in a
        simulation chunk) and wakes the loop. The deque is the only shared state (its append
        and popleft are atomic)."""
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self.sock], [], [], 0.2)
            except (OSError, ValueError):
                return
            if ready and self._read_socket(self._rxq):
                self._wake()

    def _receive(self, datagram: bytes, addr: tuple, now: float) -> None:
        if self.faults.radio_uplink(datagram, addr, now):
            return  # the radio model delivers it later (take_uplink)
        self._process(datagram, addr, now, self.faults.incoming(now))

    def _process(self, datagram: bytes, addr: tuple, now: float, times: int = 1) -> None:
        for _ in range(times):
            self.rx_count += 1
            if crtp.is_null(datagram):
                # scan probes come from a throw-away socket: answer, don't adopt the address
                self._send(crtp.header(crtp.Port.LINK, 3).to_bytes(1, "little"), addr)
                continue
            pkt = crtp.decode(datagram)
            if pkt is None:
                continue
            self.client = addr
            self.last_rx = now
            if (self.clock.lockstep and pkt.port == crtp.Port.LINK and pkt.channel == lw.CHANNEL
                    and self._lockstep(pkt.data, addr)):
                continue
            self._guard(self.core.dispatch, pkt, _Reply(self, addr))

    # -- lockstep pacing (docs/lockstep.md) ---------------------------------------------------
    def _lockstep(self, payload: bytes, addr: tuple) -> bool:
        """A lockstep query/ack from the ground station (True if it was one)."""
        msg = lw.decode(payload)
        if msg is None:
            return False
        kind, ms = msg
        self._ls_addr = addr
        if kind == lw.ACK and ms > self.clock.steps:
            self.clock.target_steps = max(self.clock.target_steps, ms)
        elif kind in (lw.ACK, lw.QUERY):  # reached already (or a query): say where we are
            self._ls_send(lw.END)
        return True

    def _ls_send(self, kind: bytes) -> None:
        if self._ls_addr is not None:
            self._send(bytes((crtp.header(crtp.Port.LINK, lw.CHANNEL),))
                       + lw.encode(kind, self.clock.steps), self._ls_addr)

    def send_later(self, delay_s: float, datagram: bytes, addr: tuple) -> None:
        """Send ``datagram`` to ``addr`` after ``delay_s`` of wall time."""
        heapq.heappush(self._later, (time.perf_counter() + delay_s, next(self._later_seq),
                                     datagram, addr))
        self._wake()

    def send_to_client(self, port: int, ch: int, payload: bytes) -> None:
        """Unsolicited packet (log data, console) to the current client, if any."""
        if self.client is not None:
            self._send(bytes((crtp.header(port, ch),)) + payload[:crtp.MAX_PAYLOAD], self.client)

    def record_log_sends(self, maxlen: int | None = 100_000) -> None:
        """Start (clearing) or, with ``maxlen=None``, stop recording :attr:`log_sends`."""
        self.log_sends = None if maxlen is None else collections.deque(maxlen=maxlen)

    def _emit_logs(self) -> None:
        logs = self.core.logs
        if self.clock.ms >= logs.next_due_ms:
            for _, payload in self._guard(logs.due, self.clock.ms) or ():
                if self.log_sends is not None and len(payload) >= 4:
                    # stamped BEFORE sendto: once the datagram is in the kernel the host can
                    # receive and act on it before this process runs again
                    self.log_sends.append((payload[0], int.from_bytes(payload[1:4], "little"),
                                           time.monotonic()))
                self.send_to_client(crtp.Port.LOG, 2, payload)

    def _send(self, datagram: bytes, addr: tuple) -> None:
        if self.faults.active:
            for d in self.faults.outgoing(time.perf_counter(), datagram, addr):
                self._sendto(d, addr)
        else:
            self._sendto(datagram, addr)

    def _sendto(self, datagram: bytes, addr: tuple) -> None:
        try:
            self.sock.sendto(datagram, addr)
            self.tx_count += 1
        except (BlockingIOError, ConnectionResetError, OSError):
            self.tx_dropped += 1  # a full buffer loses the datagram, as the radio would

    def _guard(self, fn: Callable, *args: Any) -> Any:
        try:
            return fn(*args)
        except Exception:  # noqa: BLE001 - a handler bug must never kill the vehicle
            self._record(traceback.format_exc(limit=4))
            return None

    def _record(self, msg: str) -> None:
        self.error_count += 1
        if len(self.errors) < 100:  # keep the first ones; count them all
            self.errors.append(msg)
        if os.environ.get("CFINDI_MOCK_DEBUG"):
            print(msg, flush=True)
