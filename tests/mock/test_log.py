"""Log blocks through cflib: 100 Hz streaming with correct values/timestamps, conversions, limits."""
from __future__ import annotations

import socket
import struct
import threading

import pytest
from cflib.crazyflie.log import LogConfig

from tests.mock.conftest import DEADLINE_S, close, recv_reply, wait_until


def _collect(cf, conf: LogConfig, n: int, timeout: float = DEADLINE_S) -> list[tuple[int, dict]]:
    got: list[tuple[int, dict]] = []
    done = threading.Event()

    def cb(ts, data, _conf):
        got.append((ts, dict(data)))
        if len(got) >= n:
            done.set()

    conf.data_received_cb.add_callback(cb)
    cf.log.add_config(conf)
    conf.start()
    assert done.wait(timeout), f"only {len(got)} samples"
    conf.stop()
    return got


def test_stream_100hz_values_and_timestamps(mock_factory, cflib_connect):
    m = mock_factory(seed=4)
    cf = cflib_connect(m)
    conf = LogConfig("fast", period_in_ms=10)
    for name in ("sim.t", "stateEstimate.z", "pm.vbat", "acc.z", "stabilizer.roll"):
        conf.add_variable(name, "float")
    conf.add_variable("stateEstimateZ.z", "int16_t")
    samples = _collect(cf, conf, 101)
    ts = [t for t, _ in samples]
    steps = {b - a for a, b in zip(ts, ts[1:])}
    assert steps == {10}, steps  # every 10 ms of sim time, none lost
    for t, d in samples:
        assert d["sim.t"] == pytest.approx(t / 1000.0, abs=1.5e-3)  # ms timestamps = sim clock
        assert abs(d["stateEstimate.z"]) < 0.03  # at rest on the floor, flow-deck noise
        assert 4.0 < d["pm.vbat"] <= 4.21
        assert d["acc.z"] == pytest.approx(1.0, abs=0.02)  # +1 g on z at rest (FLU)
        assert abs(d["stateEstimateZ.z"] - 1000 * d["stateEstimate.z"]) <= 1.0
    rolls = [d["stabilizer.roll"] for _, d in samples]
    assert all(r != 0.0 for r in rolls) and max(map(abs, rolls)) < 1.0  # noisy, never exactly 0


def test_fetch_type_conversion(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped")
    cf = cflib_connect(m)
    for i in (1, 2):
        m.set_param(f"motorPowerSet.m{i}", 40000)
    m.set_param("motorPowerSet.enable", 1)
    m.advance(0.5)
    conf = LogConfig("conv", period_in_ms=10)
    conf.add_variable("pm.vbat", "FP16")  # float -> IEEE half
    conf.add_variable("motor.m1", "uint8_t")  # uint16 -> low byte
    conf.add_variable("motor.m2", "float")  # uint16 -> float
    conf.add_variable("sim.w1", "int16_t")  # float -> C truncation
    conf.add_variable("sim.w1", "float")
    got: list[dict] = []
    ev = threading.Event()
    conf.data_received_cb.add_callback(lambda ts, d, c: (got.append(dict(d)), ev.set()))
    cf.log.add_config(conf)
    conf.start()
    assert wait_until(lambda: conf.started)
    m.advance(0.03)
    assert ev.wait(DEADLINE_S)
    d = got[0]
    vbat = m.read(lambda v: v.battery.v_sensed)
    assert d["pm.vbat"] == pytest.approx(vbat, abs=2e-3) and d["pm.vbat"] != vbat
    assert d["motor.m1"] == 40000 & 0xFF
    assert d["motor.m2"] == 40000.0
    w1 = m.read(lambda v: v.x[0, 13])
    assert w1 > 1000  # the rotors spin at 40000 PWM
    # both sim.w1 entries arrive; cflib keeps the last (float) one under the name
    assert d["sim.w1"] == pytest.approx(w1, rel=1e-3)


def test_block_limits_and_error_codes(mock_factory):
    m = mock_factory(speed="stepped")
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", m.port))
    s.settimeout(2)

    def ctl(payload: bytes) -> bytes:
        s.send(b"\x5d" + payload)
        return recv_reply(s)

    try:
        assert ctl(b"\x05") == b"\x51\x05\x00\x00"  # RESET: 3-byte reply
        float_var = struct.pack("<BH", 7, 0)  # stateEstimate.x as float
        assert ctl(b"\x06\x01" + float_var * 6)[1:] == b"\x06\x01\x00"  # 24 bytes: ok
        assert ctl(b"\x07\x01" + float_var)[1:] == b"\x07\x01\x07"  # 28 > 26: E2BIG
        assert ctl(b"\x06\x01" + float_var)[1:] == b"\x06\x01\x11"  # EEXIST
        assert ctl(b"\x07\x09" + float_var)[1:] == b"\x07\x09\x02"  # ENOENT (no block 9)
        assert ctl(b"\x06\x02" + struct.pack("<BH", 7, 60000))[1:] == b"\x06\x02\x02"  # bad var
        for i in range(2, 17):
            assert ctl(bytes((6, i)) + float_var)[1:] == bytes((6, i, 0))
        assert ctl(b"\x06\x11" + float_var)[1:] == b"\x06\x11\x0c"  # 17th block: ENOMEM
        assert ctl(b"\x03\x63\x01")[1:] == b"\x03\x63\x02"  # start unknown block
        assert ctl(b"\x02\x05")[1:] == b"\x02\x05\x00"  # delete
        assert ctl(b"\x02\x05")[1:] == b"\x02\x05\x02"
        # 128 variables in total: keep appending 1-byte variables until ENOMEM
        u8 = struct.pack("<BH", 1, 0)
        statuses = []
        for blk in (1, 2, 3, 4, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16):
            for _ in range(3):
                statuses.append(ctl(bytes((7, blk)) + u8 * 6)[3])
        assert 0x0C in statuses  # ENOMEM once 128 ops are used
        assert m.server.call(lambda: m.core.logs.n_ops) == 128
        assert ctl(b"\x09\x01")[1:] == b"\x09\x01\x08"  # unknown command: ENOEXEC
    finally:
        s.close()


def test_silent_client_blocks_stop(mock_factory, cflib_connect):
    m = mock_factory()
    cf = cflib_connect(m)
    conf = LogConfig("b", period_in_ms=100)
    conf.add_variable("pm.vbat", "float")
    cf.log.add_config(conf)
    conf.start()
    assert wait_until(lambda: conf.started)
    assert m.server.call(lambda: len(m.core.logs.blocks)) == 1
    close(cf, m)  # cflib sends no stop/delete: the mock must notice the silence
    assert wait_until(lambda: m.server.call(lambda: len(m.core.logs.blocks)) == 0)
    assert m.server.client is None
