"""Unmodified cflib connects over real UDP: handshake, TOC (cold + cached), scan, reconnect.

Connect *times* are benchmark figures (`cfindi bench link`), not asserted here; the cache is
checked functionally (no TOC item is fetched on a hit)."""
from __future__ import annotations

import socket
import threading

import cflib.crtp
import pytest
from cflib.crazyflie import Crazyflie

from cfindi.errors import LinkError
from cfindi.fw import toc as fwtoc
from cfindi.mock import MockCrazyflie
from tests.mock.conftest import close, connect, recv_reply


def _item_requests(m) -> tuple[int, int]:
    s = m.core.services
    return m.server.call(lambda: (s[5].toc_item_requests, s[2].toc_item_requests))


def test_connect_cold_then_cached(mock_factory, tmp_path):
    m = mock_factory()
    cf = connect(m.uri, str(tmp_path))
    log_names = {f"{g}.{n}" for g, v in cf.log.toc.toc.items() for n in v}
    param_names = {f"{g}.{n}" for g, v in cf.param.toc.toc.items() for n in v}
    close(cf, m)
    n_log, n_param = _item_requests(m)
    assert (n_log, n_param) == (len(m.core.log_toc.entries), len(m.core.param_toc.entries))
    # every general firmware name is in the TOC with its type
    for spec in fwtoc.LOG_VARS:
        assert spec.name in log_names
    for spec in fwtoc.PARAMS:
        assert spec.name in param_names
    assert {"sim.x", "sim.w1", "sim.addMass", "sim.windX"} <= log_names | param_names
    # both TOCs were cached under different keys (Pitfall 1)
    files = sorted(p.name for p in tmp_path.glob("*.json"))
    assert len(files) == 2
    cf2 = connect(m.uri, str(tmp_path))
    try:
        assert _item_requests(m) == (n_log, n_param)  # cache hit: no item fetched again
        el = cf2.log.toc.get_element_by_complete_name("stateEstimateZ.quat")
        assert el.ctype == "uint32_t"
        pe = cf2.param.toc.get_element_by_complete_name("deck.bcFlow2")
        assert pe.get_readable_access() == "RO" and pe.ctype == "uint8_t"
        assert cf2.param.get_value("deck.bcFlow2") == "1"
        assert cf2.param.get_value("firmware.revision0") == str(0x2A18FC29)
        assert cf2.platform.get_protocol_version() == fwtoc.CRTP_PROTOCOL_VERSION
    finally:
        close(cf2, m)


def test_param_defaults_match_catalogue(mock_factory, cflib_connect):
    m = mock_factory()
    cf = cflib_connect(m)
    for spec in fwtoc.PARAMS:
        if spec.name in ("stabilizer.controller", "stabilizer.estimator", "deck.bcFlow2"):
            continue  # auto-select resolves 0 to the firmware's choice (PID, Kalman); the deck
        got = float(cf.param.get_value(spec.name))
        assert got == pytest.approx(float(spec.default), rel=1e-6), spec.name
    assert cf.param.get_value("stabilizer.controller") == "1"
    assert cf.param.get_value("stabilizer.estimator") == "2"
    assert cf.param.get_value("deck.bcFlow2") == "1"  # the default mock has a flow deck


def test_reconnect_same_object(mock_factory):
    m = mock_factory()
    cf = Crazyflie(rw_cache=None)
    for _ in range(3):
        ev = threading.Event()
        cb = lambda uri: ev.set()  # noqa: E731
        cf.fully_connected.add_callback(cb)
        cf.open_link(m.uri)
        assert ev.wait(30)  # a full connect: a deadline, not a pace
        cf.fully_connected.remove_callback(cb)
        close(cf, m)


def test_scan_lists_the_mock():
    m = None
    for port in range(19859, 19849, -1):  # free port in cflib's scan range
        try:
            m = MockCrazyflie(port=port)
            break
        except LinkError:
            continue
    assert m is not None, "every port of cflib's scan range 19850-19859 is in use"
    try:
        found = [uri for uri, _ in cflib.crtp.scan_interfaces()]
        assert f"udp://127.0.0.1:{m.port}" in found
    finally:
        m.stop()


def test_replies_from_bound_socket_and_masked_link_bits(mock_factory):
    m = mock_factory()
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", m.port))  # a connected socket drops foreign sources
    s.settimeout(2)

    def reply() -> bytes:
        return recv_reply(s)

    try:
        s.send(bytes((0xF1,)) + b"\x00")  # link source with link bits 0
        assert reply()[1:19] == b"Bitcraze Crazyflie"
        s.send(bytes((0xFD,)) + b"\x00")  # same with link bits 0x0C
        rep = reply()
        assert rep[0] >> 4 == 15 and rep[0] & 3 == 1 and len(rep) == 31
        s.send(b"\xdd\x00")
        assert reply() == b"\xd1\x00\x0c\x00\x00\x00"
    finally:
        s.close()


def test_two_instances_bind_conflict(mock_factory):
    m = mock_factory()
    with pytest.raises(LinkError):
        MockCrazyflie(port=m.port)
