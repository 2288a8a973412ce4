"""Fixtures: in-process mocks on ephemeral ports and connected unmodified cflib clients.

Usage from any test package (copy or import ``tests.mock.conftest`` helpers)::

    def test_x(mock_factory, cflib_connect):
        m = mock_factory(speed="stepped", seed=3)     # MockCrazyflie, stopped at teardown
        cf = cflib_connect(m)                        # cflib Crazyflie, fully connected
"""
from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

import pytest

import cflib.crtp
from cflib.crazyflie import Crazyflie

from cfindi.mock import MockCrazyflie

cflib.crtp.init_drivers()

#: deadline [s] of a waited condition that should hold: generous (it costs nothing when the
#: condition holds; 2-5 s deadlines tripped on this 2-core VM under load and hypervisor pauses)
DEADLINE_S = 30.0


def wait_until(pred: Callable[[], bool], timeout: float = DEADLINE_S, poll: float = 0.005) -> bool:
    """Condition wait with a deadline (polls ``pred``; not a fixed sleep)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(poll)
    return pred()


def recv_reply(sock) -> bytes:
    """Next datagram from the mock that is not console text (port 0: the supervisor prints its
    state changes to the client right after boot)."""
    while True:
        d = sock.recv(64)
        if not d or d[0] >> 4 != 0:
            return d




def on_board(m: MockCrazyflie, name: str):
    """The value of parameter ``name`` in the mock's store (read on its loop thread)."""
    return m.server.call(lambda: m.core.params.get(name))


def set_and_wait(cf: Crazyflie, m: MockCrazyflie, name: str, value, expect=None,
                 timeout: float = DEADLINE_S) -> None:
    """``cf.param.set_value(name, value)``, then wait for its echo *without stepping the mock's
    clock*, and check that the mock's store holds ``expect`` (default ``value``, float32
    rounding allowed).

    cflib only queues the write on its param thread, so a stepped/lockstep test that advances
    the clock right after ``set_value`` lets the write land at a sim time that depends on thread
    scheduling (the gust test: vy 0.041 < 0.05 in CI). The mock applies a write and then echoes
    it, without simulating, so once the echo is here the write acts from the current sim instant
    on. The echo (not the store) is what is waited for: a parameter the firmware clears itself
    (``kalman.resetEstimation``, ``expect=0``) reads the same before and after the write."""
    group, short = name.split(".", 1)
    echoed = threading.Event()

    def on_echo(_name, _value) -> None:
        echoed.set()

    cf.param.add_update_callback(group=group, name=short, cb=on_echo)
    try:
        cf.param.set_value(name, value)
        assert echoed.wait(timeout), f"no echo of the write {name} = {value} in {timeout} s"
    finally:
        cf.param.remove_update_callback(group=group, name=short, cb=on_echo)
    want, got = float(value if expect is None else expect), float(on_board(m, name))
    assert math.isclose(got, want, rel_tol=1e-6, abs_tol=1e-12), f"{name}: {got} on board"


def connect(uri: str, cache: str | None = None, timeout: float = DEADLINE_S) -> Crazyflie:
    """Open an unmodified cflib Crazyflie and wait for fully_connected."""
    cf = Crazyflie(rw_cache=cache)
    ev = threading.Event()
    failed: list[str] = []
    cf.fully_connected.add_callback(lambda uri: ev.set())
    cf.connection_failed.add_callback(lambda uri, msg: (failed.append(msg), ev.set()))
    cf.open_link(uri)
    if not ev.wait(timeout) or failed:
        cf.close_link()
        raise AssertionError(f"cflib did not connect to {uri}: {failed or 'timeout'}")
    return cf


def close(cf: Crazyflie, m: MockCrazyflie | None = None) -> None:
    """``cf.close_link()``; with the mock given, without cflib's 1 s receive-timeout wait.

    cflib's UDP receive thread only notices the close when a datagram arrives or its 1 s socket
    timeout expires. While the close is in progress the mock sends empty console packets to the
    client (harmless: cflib's console decodes them to ''), so it returns within milliseconds.
    """
    if m is None:
        cf.close_link()
        return
    t = threading.Thread(target=cf.close_link, name="cflib-close")
    t.start()
    while t.is_alive():
        try:
            m.server.call(lambda: m.server.send_to_client(0, 0, b""), timeout=1.0)
        except Exception:  # noqa: BLE001 - mock already stopped: plain close then
            pass
        t.join(0.01)


@pytest.fixture
def cflib_connect():
    """``cflib_connect(m_or_uri, cache=None)`` -> fully connected cflib Crazyflie (closed at
    teardown; pass the MockCrazyflie itself for a fast close)."""
    opened: list[tuple[Crazyflie, MockCrazyflie | None]] = []

    def make(target, cache: str | None = None) -> Crazyflie:
        m = target if isinstance(target, MockCrazyflie) else None
        cf = connect(m.uri if m else target, cache)
        opened.append((cf, m))
        return cf

    yield make
    for cf, m in opened:
        close(cf, m)
