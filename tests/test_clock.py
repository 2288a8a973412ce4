"""The ground station's clock: wall clock waits, lockstep clock waits without and with a
driver (the tick/settle logic, driven here by hand), the lockstep wire codec."""
from __future__ import annotations

import threading
import time

import pytest

from cfindi import lockstep_wire as lw
from cfindi.clock import LockstepClock, WallClock, as_clock, is_lockstep


def test_wall_clock_waits_for_a_condition_or_its_timeout():
    c = WallClock()
    t0 = time.monotonic()
    assert c.wait_for(lambda: False, 0.05) is False
    assert time.monotonic() - t0 >= 0.05
    ev = threading.Event()
    threading.Timer(0.02, ev.set).start()
    t0 = time.monotonic()
    assert c.wait_for(ev.is_set, 5.0, wake=ev) is True
    assert time.monotonic() - t0 < 2.0


def test_as_clock_wraps_callables_and_refuses_others():
    fake = [10.0]
    c = as_clock(lambda: fake[0])
    assert c() == 10.0 and c.now() == 10.0 and not is_lockstep(c)
    assert as_clock(None)() == pytest.approx(time.monotonic(), abs=1.0)
    lc = LockstepClock()
    assert as_clock(lc) is lc and is_lockstep(lc)
    with pytest.raises(TypeError):
        as_clock(3.0)
    with pytest.raises(ValueError):
        LockstepClock(period_s=0.0)


def test_wire_codec_round_trip_and_rejects_foreign_payloads():
    for kind in (lw.QUERY, lw.ACK, lw.BEGIN, lw.END):
        assert lw.decode(lw.encode(kind, 123456)) == (kind, 123456)
    assert lw.decode(lw.encode(lw.ACK, -5)) == (lw.ACK, 0)
    assert lw.decode(b"") is None and lw.decode(b"LSX\0\0\0\0") is None
    assert lw.decode(b"hello world") is None  # e.g. cflib's own link-sink bandwidth data


def test_lockstep_time_moves_only_on_ticks_and_waiters_wake_at_their_deadline():
    c = LockstepClock(settle_s=2.0)

    class _FakeDriver:  # attached: waits are on sim time only
        pass

    c._driver = _FakeDriver()
    stop = threading.Event()
    woke: list[float] = []

    def participant():
        c.participate()
        for _ in range(3):
            c.sleep(0.025)
            woke.append(c.now())

    c._tick(0, stop)  # the first message anchors the clock: sim 0 ms = clock 0 s
    t = threading.Thread(target=participant)
    t.start()
    for ms in range(10, 110, 10):
        c._wait_blocked_for_test(t, stop)
        c._tick(ms, stop)
    t.join(2.0)
    assert not t.is_alive()
    # each sleep of 25 ms ends at the first tick at or after its deadline, in sim time
    assert woke == pytest.approx([0.03, 0.06, 0.09])
    assert c.settle_timeouts == 0


def test_lockstep_settle_waits_for_the_participant_and_times_out_when_it_never_returns():
    c = LockstepClock(settle_s=0.2)
    c._driver = object()
    stop = threading.Event()
    release, joined = threading.Event(), threading.Event()
    c._tick(0, stop)

    def busy():
        c.participate()
        joined.set()
        release.wait(5.0)  # blocked outside the clock

    t = threading.Thread(target=busy)
    t.start()
    # a participant before the tick (was: a fixed 50 ms sleep, which a loaded machine can
    # outlast before the thread has even started); whether it is still between set() and its
    # wait or already in it, it makes no progress for settle_s: a timeout either way
    assert joined.wait(30.0)
    t0 = time.monotonic()
    c._tick(10, stop)
    assert time.monotonic() - t0 >= 0.2 and c.settle_timeouts == 1
    release.set()
    t.join(2.0)
    c._tick(20, stop)  # a finished participant does not hold time
    assert c.settle_timeouts == 1 and c.now() == pytest.approx(0.02)


def test_lockstep_wait_without_a_driver_runs_on_wall_time():
    c = LockstepClock()
    t0 = time.monotonic()
    assert c.wait_for(lambda: False, 0.05) is False
    assert time.monotonic() - t0 >= 0.05 and c.now() == 0.0


def _busy_participant(c: LockstepClock, seconds: float, started: threading.Event,
                      done: list[float] | None = None) -> None:
    """Participate, then compute (Python bytecode: visible progress) for ``seconds`` of wall;
    ``done`` gets the wall time [s] the computing ended."""
    c.participate()
    started.set()
    end = time.monotonic() + seconds
    if done is not None:
        done.append(end)
    n = 0
    while time.monotonic() < end:
        n += 1
    c.sleep(0.01)


def test_lockstep_settle_waits_for_a_slow_participant_that_makes_progress():
    """A participant computing 3x longer than settle_s (a loaded machine) is waited for, not a
    settle timeout; the wait still ends as soon as it blocks in the clock."""
    c = LockstepClock(settle_s=0.2)
    c._driver = object()
    stop, started = threading.Event(), threading.Event()
    c._tick(0, stop)
    end: list[float] = []
    t = threading.Thread(target=_busy_participant, args=(c, 0.6, started, end))
    t.start()
    assert started.wait(30.0)
    c._tick(10, stop)
    assert c.settle_timeouts == 0
    # it did wait for the participant: the tick ended after its computing (was: >= 0.5 s from
    # a t0 taken when this thread woke, which a loaded machine can delay past the start)
    assert time.monotonic() >= end[0]
    c._tick(20, stop)
    t.join(5.0)
    assert not t.is_alive()


def test_lockstep_settle_counts_a_participant_busy_forever_as_a_timeout():
    c = LockstepClock(settle_s=0.05)
    c._driver = object()
    stop, started = threading.Event(), threading.Event()
    c._tick(0, stop)
    t = threading.Thread(target=_busy_participant, args=(c, 1.0, started))
    t.start()
    assert started.wait(5.0)
    c._tick(10, stop)  # busy with progress, but for more than SETTLE_BUSY_MAX x settle_s
    assert c.settle_timeouts == 1
    c._driver = None  # undriven: its last sleep runs on wall time
    t.join(5.0)
    assert not t.is_alive()


def test_lockstep_settle_does_not_count_a_pause_of_the_driver(monkeypatch):
    """A gap between two looks (the VM paused, the driver not scheduled) counts at most
    SETTLE_LOOK_S: simulated here by a monotonic clock that jumps 5 s once."""
    import cfindi.clock as clock_mod

    c = LockstepClock(settle_s=0.3)
    c._driver = object()
    stop, release = threading.Event(), threading.Event()
    c._tick(0, stop)

    def blocked():
        c.participate()
        release.wait(5.0)  # blocked outside the clock, no progress
        c.sleep(0.01)

    t = threading.Thread(target=blocked)
    t.start()
    jumped = []

    def jumping() -> float:
        if not jumped:
            jumped.append(1)
            return time.monotonic()
        return time.monotonic() + 5.0

    threading.Timer(0.15, release.set).start()  # the participant returns after 0.15 s
    monkeypatch.setattr(clock_mod, "_wall", jumping)
    c._tick(10, stop)
    assert c.settle_timeouts == 0  # 5 s of wall "passed", but only ~0.15 s were looked at
    c._driver = None
    t.join(5.0)
    assert not t.is_alive()
