"""Fault injection: loss both ways, latency + jitter, duplication, a silent link (run time)."""
from __future__ import annotations

import socket
import time

import pytest
from cflib.crazyflie.log import LogConfig

from cfindi.mock.faults import FaultConfig
from tests.mock.conftest import DEADLINE_S, recv_reply, set_and_wait, wait_until


def _sock(m) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", m.port))
    return s


_SEQ = [0]
#: how long an echo that must not come is waited for [s] (one that must come: DEADLINE_S)
LOST_S = 0.3


def _echo_rtt(s: socket.socket, timeout: float = DEADLINE_S) -> float | None:
    """Round trip of one echo (other packets, e.g. console text, and stale echoes skipped);
    None if none came within ``timeout``."""
    _SEQ[0] += 1
    payload = _SEQ[0].to_bytes(9, "little")
    s.settimeout(timeout)
    t = time.perf_counter()
    s.send(b"\xfc" + payload)
    try:
        while s.recv(64)[1:] != payload:
            pass
    except socket.timeout:
        return None
    return time.perf_counter() - t


def test_latency_jitter_loss_dup(mock_factory):
    m = mock_factory(faults=FaultConfig(latency_ms=20, jitter_ms=5))
    s = _sock(m)
    try:
        rtts = [_echo_rtt(s) for _ in range(10)]
        assert all(r is not None and r > 0.019 for r in rtts)  # >= the injected 20 ms
        m.set_faults(latency_ms=0, jitter_ms=0, loss_in=1.0)
        assert _echo_rtt(s, LOST_S) is None  # request lost
        m.set_faults(loss_in=0.0, loss_out=1.0)
        assert _echo_rtt(s, LOST_S) is None  # reply lost
        m.set_faults(loss_out=0.0, dup_out=1.0)
        assert _echo_rtt(s) is not None
        assert recv_reply(s)[1:] == _SEQ[0].to_bytes(9, "little")  # the duplicate
        m.set_faults(dup_out=0.0, loss_in=0.5)
        # 40 requests at once, then every answer that comes (was: 50 ms per echo, so an answer
        # scheduled late under load counted as lost)
        sent = {(1000 + k).to_bytes(9, "little") for k in range(40)}
        for p in sorted(sent):
            s.send(b"\xfc" + p)
        answered: set[bytes] = set()
        s.settimeout(2.0)  # quiet this long after the last answer: all that will come are in
        try:
            while answered != sent:
                d = s.recv(64)
                if d[1:] in sent:
                    answered.add(d[1:])
        except socket.timeout:
            pass
        assert 8 < len(answered) < 32  # seeded Bernoulli(0.5)
    finally:
        s.close()


def test_bad_fault_values_rejected(mock_factory):
    from cfindi.errors import ConfigError
    m = mock_factory()
    with pytest.raises(ConfigError):
        m.set_faults(loss_in=2.0)
    with pytest.raises(ConfigError):
        m.set_faults(bogus=1.0)


def test_silent_link_via_param_stops_logging(mock_factory, cflib_connect):
    m = mock_factory()
    cf = cflib_connect(m)
    conf = LogConfig("b", period_in_ms=50)
    conf.add_variable("pm.vbat", "float")
    cf.log.add_config(conf)
    conf.start()
    assert wait_until(lambda: conf.started)
    # the echo still arrives, then silence (wall time). The mock's loop must look at the link
    # once between 1 s (client timeout) and the end of the silence: 2 s of slack, not 0.5 s
    # (1500 ms) as before, so a loop scheduled late on a loaded machine still sees it.
    set_and_wait(cf, m, "sim.silentMs", 3000)
    assert wait_until(lambda: m.server.call(lambda: len(m.core.logs.blocks)) == 0)
    assert m.server.faults.dropped_in > 0  # cflib's pings were swallowed


def test_crtpsrv_echo_delay_param(mock_factory, cflib_connect):
    m = mock_factory()
    cf = cflib_connect(m)
    set_and_wait(cf, m, "crtpsrv.echoDelay", 30)  # fw crtpservice.c: echo after N ms
    s = _sock(m)
    try:
        assert _echo_rtt(s) > 0.029
    finally:
        s.close()
