"""Fault injection: loss both ways, latency + jitter, duplication, a silent link (run time)."""
from __future__ import annotations

import socket
import time

import pytest
from cflib.crazyflie.log import LogConfig

from cfindi.mock.faults import FaultConfig
from tests.mock.conftest import recv_reply, wait_until


def _sock(m) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", m.port))
    s.settimeout(0.3)
    return s


_SEQ = [0]


def _echo_rtt(s: socket.socket) -> float | None:
    """Round trip of one echo (other packets, e.g. console text, and stale echoes skipped)."""
    _SEQ[0] += 1
    payload = _SEQ[0].to_bytes(9, "little")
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
        assert _echo_rtt(s) is None  # request lost
        m.set_faults(loss_in=0.0, loss_out=1.0)
        assert _echo_rtt(s) is None  # reply lost
        m.set_faults(loss_out=0.0, dup_out=1.0)
        assert _echo_rtt(s) is not None
        assert recv_reply(s)[1:] == _SEQ[0].to_bytes(9, "little")  # the duplicate
        m.set_faults(dup_out=0.0, loss_in=0.5)
        s.settimeout(0.05)
        answered = sum(_echo_rtt(s) is not None for _ in range(40))
        assert 8 < answered < 32  # seeded Bernoulli(0.5)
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
    cf.param.set_value("sim.silentMs", 1500)  # the echo still arrives, then silence
    assert wait_until(lambda: cf.param.get_value("sim.silentMs") == "1500", timeout=2)
    assert wait_until(lambda: m.server.call(lambda: len(m.core.logs.blocks)) == 0, timeout=3)
    assert m.server.faults.dropped_in > 0  # cflib's pings were swallowed


def test_crtpsrv_echo_delay_param(mock_factory, cflib_connect):
    m = mock_factory()
    cf = cflib_connect(m)
    cf.param.set_value("crtpsrv.echoDelay", 30)  # fw crtpservice.c: echo after N ms
    assert wait_until(lambda: cf.param.get_value("crtpsrv.echoDelay") == "30")
    s = _sock(m)
    try:
        assert _echo_rtt(s) > 0.029
    finally:
        s.close()
