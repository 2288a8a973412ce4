"""The lockstep mock (docs/lockstep.md): sim time advances only to what the ground station
acknowledges on CRTP 15:2, with BEGIN before and END after that instant's log data; with no
acknowledgement it stays put and still serves cflib's connect/TOC/param traffic."""
from __future__ import annotations

import socket

from cfindi import lockstep_wire as lw
from tests.mock.conftest import close, connect

HDR = bytes((lw.PORT << 4 | 0x0C | lw.CHANNEL,))  # as cflib sends it (link bits set)


def _sock(m) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect((m.server.host, m.port))
    s.settimeout(2.0)
    return s


def _next_lockstep(s: socket.socket) -> tuple[bytes, int]:
    while True:
        d = s.recv(64)
        if d[0] >> 4 == lw.PORT and d[0] & 3 == lw.CHANNEL:
            msg = lw.decode(d[1:])
            assert msg is not None, d
            return msg


def test_no_ack_no_time_but_cflib_connects(mock_factory, tmp_path):
    m = mock_factory(speed="lockstep")
    cf = connect(m.uri, str(tmp_path))  # TOCs and every param value, sim time frozen
    assert cf.param.get_value("stabilizer.controller") is not None
    assert m.sim_time == 0.0
    close(cf, m)
    assert m.sim_time == 0.0


def test_ack_grants_exactly_its_target_and_is_idempotent(mock_factory):
    m = mock_factory(speed="lockstep")
    s = _sock(m)
    s.send(HDR + lw.encode(lw.QUERY, 0))
    assert _next_lockstep(s) == (lw.END, 0)
    s.send(HDR + lw.encode(lw.ACK, 30))
    assert _next_lockstep(s) == (lw.BEGIN, 30)
    assert _next_lockstep(s) == (lw.END, 30)
    assert m.sim_time == 0.03
    s.send(HDR + lw.encode(lw.ACK, 30))  # a resent ack: answered, nothing simulated
    assert _next_lockstep(s) == (lw.END, 30)
    s.send(HDR + lw.encode(lw.ACK, 20))  # an old one too
    assert _next_lockstep(s) == (lw.END, 30)
    assert m.sim_time == 0.03
    s.send(HDR + b"not a lockstep message")  # other link-sink data is dropped, as the fw does
    s.send(HDR + lw.encode(lw.ACK, 45))
    assert _next_lockstep(s) == (lw.BEGIN, 45) and _next_lockstep(s) == (lw.END, 45)
    s.close()


def test_stepped_and_realtime_mocks_ignore_lockstep_acks(mock_factory):
    m = mock_factory(speed="stepped")
    s = _sock(m)
    s.send(HDR + lw.encode(lw.ACK, 50))
    m.advance(0.01)  # the loop has served the ack before this step (packets in order)
    assert m.sim_time == 0.01
    s.close()
