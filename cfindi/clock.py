"""The ground station's one clock: wall time against a real Crazyflie, simulated time against a
lockstep mock (docs/lockstep.md).

Every ground-station timer (offboard loop, failsafes, mission steps, stale-telemetry and link
monitors) reads a :class:`Clock` and waits through it:

* :meth:`Clock.now` [s], monotonic (also ``clock()``: a Clock is a zero-argument callable, so
  code written for ``time.monotonic`` takes one unchanged);
* :meth:`Clock.wait_for` ``(pred, timeout)``: block until ``pred()`` is true (True) or
  ``timeout`` [s] of *this clock's* time has passed (False);
* :meth:`Clock.sleep`.

:class:`WallClock` is ``time.monotonic``. :class:`LockstepClock` is driven by a lockstep mock
(``MockCrazyflie(speed="lockstep")``) over the real cflib link: the mock advances one period only
when the ground station acknowledges the last one, and the ground station acknowledges only once
every *participant* thread (:meth:`LockstepClock.participate`, e.g. the mission runner) is blocked
in a clock wait. The wire protocol (CRTP port 15 channel 2, the link "sink" the firmware ignores)
is in :mod:`cfindi.lockstep_wire`.
"""
from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

from cfindi import lockstep_wire as W
from cfindi.thread_progress import position as _position, where as _where

_log = logging.getLogger(__name__)


@runtime_checkable
class Clock(Protocol):
    """What ground-station code needs of a clock."""

    def now(self) -> float:
        """Current time [s] (monotonic)."""

    def __call__(self) -> float:
        """Same as :meth:`now`."""

    def wait_for(self, pred: Callable[[], bool], timeout: float, *,
                 wake: threading.Event | None = None) -> bool:
        """Until ``pred()`` (True) or ``timeout`` [s] of this clock (False). ``wake``: an event
        set when ``pred`` may have become true (wall clock: wakes the wait at once). ``pred``
        must be cheap and never block (a lockstep clock evaluates it at each tick on its driver
        thread): read state, do not ask the vehicle."""

    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` [s] of this clock pass."""


class WallClock:
    """``time.monotonic``; waits poll ``pred`` every ``poll`` [s] of wall time (or on ``wake``)."""

    lockstep = False

    def __init__(self, now: Callable[[], float] = time.monotonic, poll: float = 0.005) -> None:
        self._now = now
        self.poll = poll

    def now(self) -> float:
        return self._now()

    def __call__(self) -> float:
        return self._now()

    def wait_for(self, pred: Callable[[], bool], timeout: float, *,
                 wake: threading.Event | None = None) -> bool:
        deadline = self._now() + timeout
        idle = threading.Event()  # never set: a plain poll
        while True:
            if pred():
                return True
            left = deadline - self._now()
            if left <= 0:
                return bool(pred())
            # ``wake`` is never cleared here (it may be what ``pred`` reads); once set, poll
            ev = wake if wake is not None and not wake.is_set() else idle
            ev.wait(min(left, self.poll))

    def sleep(self, seconds: float) -> None:
        self.wait_for(lambda: False, seconds)


WALL = WallClock()


def as_clock(clock: Any) -> Clock:
    """A :class:`Clock` from a Clock, a plain ``() -> float`` callable (waits on wall time), or
    None (:data:`WALL`)."""
    if clock is None:
        return WALL
    if hasattr(clock, "wait_for") and hasattr(clock, "now"):
        return clock
    if callable(clock):
        return WallClock(clock)
    raise TypeError(f"not a clock: {clock!r}")


class _Waiter:
    __slots__ = ("thread", "deadline", "pred", "done", "result")

    def __init__(self, thread: threading.Thread, deadline: float, pred: Callable[[], bool]) -> None:
        self.thread, self.deadline, self.pred = thread, deadline, pred
        self.done = False
        self.result = False


class LockstepClock:
    """Simulated time of a lockstep mock, received over the link (see the module docstring).

    Args:
        period_s: the lockstep period (one acknowledgement per period) [s]; the control period.
        settle_s: wall time [s] without progress (see :meth:`_settle`) the driver waits for a
            woken participant to block again before it advances anyway (a participant blocked
            outside the clock, e.g. on a link reply; counted in :attr:`settle_timeouts`: a run
            with any is not guaranteed deterministic).
        stall_s: wall time [s] without an answer from the mock after which this clock runs on
            wall time (so link-loss failsafes still fire against a dead mock) until it answers.
    """

    lockstep = True

    def __init__(self, period_s: float = 0.01, settle_s: float = 1.0, stall_s: float = 3.0) -> None:
        if not 0.001 <= period_s <= 1.0:
            raise ValueError(f"lockstep period {period_s} s outside 1 ms..1 s")
        self.period_ms = int(round(period_s * 1e3))
        self.settle_s, self.stall_s = settle_s, stall_s
        self._t = 0.0
        self._base: float | None = None  # _t - sim time at the last (re)anchor
        self._cond = threading.Condition()
        self._waiters: list[_Waiter] = []
        self._participants: set[threading.Thread] = set()
        self._blocked: set[threading.Thread] = set()
        self._driver: _Driver | None = None
        self.ticks = 0
        self.settle_timeouts = 0
        self.stalls = 0

    # -- Clock ------------------------------------------------------------------------------
    def now(self) -> float:
        return self._t

    def __call__(self) -> float:
        return self._t

    @property
    def attached(self) -> bool:
        return self._driver is not None

    def participate(self, thread: threading.Thread | None = None) -> None:
        """Time advances only while ``thread`` (default: the calling one) is blocked in a clock
        wait, or has ended: its actions between two waits happen at one instant of sim time."""
        with self._cond:
            self._participants.add(thread or threading.current_thread())
            self._cond.notify_all()

    def leave(self, thread: threading.Thread | None = None) -> None:
        with self._cond:
            self._participants.discard(thread or threading.current_thread())
            self._cond.notify_all()

    def wait_for(self, pred: Callable[[], bool], timeout: float, *,
                 wake: threading.Event | None = None) -> bool:
        if pred():
            return True
        me = threading.current_thread()
        w = _Waiter(me, self._t + timeout, pred)
        wall_deadline = None
        with self._cond:
            self._waiters.append(w)
            self._blocked.add(me)
            self._cond.notify_all()
            while not w.done:
                if self._driver is None:  # not driven (yet): wall time, simulated time frozen
                    if wall_deadline is None:
                        wall_deadline = time.monotonic() + timeout
                    if pred() or time.monotonic() >= wall_deadline:
                        w.done, w.result = True, bool(pred())
                        break
                self._cond.wait(0.005 if self._driver is None else 0.05)
            if w in self._waiters:
                self._waiters.remove(w)
            self._blocked.discard(me)
        return w.result

    def sleep(self, seconds: float) -> None:
        self.wait_for(lambda: False, seconds)

    # -- the link (Vehicle) -----------------------------------------------------------------
    def attach(self, cf: Any) -> None:
        """Start driving the mock behind cflib Crazyflie ``cf`` (connected)."""
        self.detach()
        with self._cond:
            self._base = None
            self._driver = _Driver(self, cf)
        self._driver.start()

    def detach(self) -> None:
        d = self._driver
        if d is not None:
            d.stop()
        with self._cond:
            self._driver = None
            self._cond.notify_all()

    # -- driver side ------------------------------------------------------------------------
    def _set_sim(self, sim_ms: int) -> None:
        """The mock has reached ``sim_ms`` (sim time, ms): this clock reads the same instant."""
        with self._cond:
            if self._base is None:
                self._base = self._t - sim_ms * 1e-3
            self._t = max(self._t, self._base + sim_ms * 1e-3)

    def _free_run(self, dt: float) -> None:
        with self._cond:
            self._t += dt
            self._base = None  # re-anchored at the next answer

    def _release_due(self) -> None:
        """(driver thread) Wake the waiters whose predicate holds or whose deadline passed."""
        with self._cond:
            for w in self._waiters:
                if w.done:
                    continue
                ok = bool(w.pred())
                if ok or self._t >= w.deadline - 1e-9:
                    w.done, w.result = True, ok
                    self._blocked.discard(w.thread)
            self._cond.notify_all()

    def _settle(self, stop: threading.Event) -> bool:
        """(driver thread) Wait until every participant is blocked in the clock or gone. The
        timeout counts only time a busy participant made no progress (:func:`_position`), each
        look counting at most :data:`SETTLE_LOOK_S`: slow computing on a loaded machine or a VM
        pause is no timeout; blocked outside the clock is one after ``settle_s``, busy for ever
        after :data:`SETTLE_BUSY_MAX` x ``settle_s``."""
        idle = busy_total = 0.0
        seen: dict[int, tuple] = {}
        last = _wall()
        with self._cond:
            while not stop.is_set():
                busy = [t for t in self._participants if t.is_alive() and t not in self._blocked]
                self._participants = {t for t in self._participants if t.is_alive()}
                if not busy:
                    return True
                now = _wall()
                look, last = min(now - last, SETTLE_LOOK_S), now
                busy_total += look
                progressed = False
                for t in busy:
                    where = _position(t)
                    progressed |= where is not None and seen.get(t.ident) not in (None, where)
                    seen[t.ident] = where
                idle = 0.0 if progressed else idle + look
                if idle >= self.settle_s or busy_total >= SETTLE_BUSY_MAX * self.settle_s:
                    self.settle_timeouts += 1
                    _log.warning("lockstep: %s still busy (%.1f s without progress, %.1f s in "
                                 "all); advancing anyway%s", busy[0].name, idle, busy_total,
                                 _where(busy[0]))
                    return False
                self._cond.wait(0.02)
            return False

    def _wait_blocked_for_test(self, thread: threading.Thread, stop: threading.Event,
                               timeout: float = 2.0) -> None:
        """Tests: wait (wall) until ``thread`` is blocked in a clock wait or has ended."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while (thread.is_alive() and thread not in self._blocked and not stop.is_set()
                   and time.monotonic() < deadline):
                self._cond.wait(0.01)

    def _tick(self, sim_ms: int, stop: threading.Event) -> None:
        self._set_sim(sim_ms)
        self.ticks += 1
        self._release_due()
        self._settle(stop)


_wall = time.monotonic  #: the settle wait's wall clock (one name: the tests replace it)
#: wall time one look of the settle wait counts at most [s] (a longer gap: the driver itself was
#: not scheduled, e.g. a VM pause, and saw nothing of the participant meanwhile)
SETTLE_LOOK_S = 0.1
#: a participant busy (with progress) this many ``settle_s`` in one settle wait is a timeout
SETTLE_BUSY_MAX = 10


class _Driver:
    """Sends the acknowledgements and turns the mock's tick messages into clock time."""

    def __init__(self, clock: LockstepClock, cf: Any) -> None:
        self.clock, self.cf = clock, cf
        self._ends: list[int] = []
        self._ev = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="cfindi-lockstep", daemon=True)

    def start(self) -> None:
        self.cf.add_header_callback(self._on_packet, W.PORT, W.CHANNEL)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._ev.set()
        with self.clock._cond:
            self.clock._cond.notify_all()
        try:
            self.cf.remove_header_callback(self._on_packet, W.PORT, W.CHANNEL)
        except Exception:  # noqa: BLE001 - cflib object already torn down
            pass
        if self._thread is not threading.current_thread() and self._thread.is_alive():
            self._thread.join(2.0)

    def _on_packet(self, pk: Any) -> None:
        """cflib's incoming thread, in arrival order: BEGIN before the period's log data sets the
        time the samples are stamped with; END (after them) hands the period to the driver."""
        msg = W.decode(bytes(pk.data))
        if msg is None:
            return
        kind, ms = msg
        if kind == W.BEGIN:
            self.clock._set_sim(ms)
        elif kind == W.END:
            self.clock._set_sim(ms)
            self._ends.append(ms)
            self._ev.set()

    def _send(self, kind: bytes, ms: int) -> None:
        from cflib.crtp.crtpstack import CRTPPacket

        pk = CRTPPacket()
        pk.set_header(W.PORT, W.CHANNEL)
        pk.data = W.encode(kind, ms)
        try:
            self.cf.send_packet(pk)
        except Exception as exc:  # noqa: BLE001 - the link monitor reports a dead link
            _log.debug("lockstep ack not sent: %s", exc)

    def _run(self) -> None:
        clock = self.clock
        self._send(W.QUERY, 0)
        last_ack: tuple[bytes, int] = (W.QUERY, 0)
        t_sent = time.monotonic()
        stalled = False
        while not self._stop.is_set():
            if not self._ev.wait(0.05):
                waited = time.monotonic() - t_sent
                if waited > clock.stall_s:
                    if not stalled:
                        clock.stalls += 1
                        _log.warning("lockstep: no answer from the mock for %.1f s: "
                                     "running on wall time until it answers", waited)
                        stalled = True
                    clock._free_run(0.05)
                    clock._release_due()
                    if int(waited * 2) != int((waited - 0.05) * 2):  # resend every 0.5 s
                        self._send(*last_ack)
                continue
            self._ev.clear()
            if not self._ends:
                continue
            ms = max(self._ends)
            self._ends.clear()
            stalled = False
            clock._tick(ms, self._stop)
            if self._stop.is_set():
                break
            last_ack = (W.ACK, ms + clock.period_ms)
            self._send(*last_ack)
            t_sent = time.monotonic()


def is_lockstep(clock: Any) -> bool:
    """True for a clock driven by a lockstep mock."""
    return bool(getattr(clock, "lockstep", False))


__all__ = ["Clock", "WallClock", "WALL", "LockstepClock", "as_clock", "is_lockstep"]
