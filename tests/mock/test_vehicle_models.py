"""Vehicle-side models: IMU low-pass filters, battery sag, estimate noise, log timestamp wrap."""
from __future__ import annotations

import socket
import struct

import numpy as np
import pytest
from scipy import signal

from cfindi.mock.imu import EstimateNoise, Lpf2p
from cfindi.mock.logblocks import LogBlocks, convert
from cfindi.mock.toc import LogToc
from tests.mock.conftest import recv_reply
from tests.mock.test_setpoints import _stream


@pytest.mark.parametrize("cutoff", [80.0, 30.0])
def test_lpf2p_is_a_unit_gain_butterworth(cutoff):
    f = Lpf2p(1000.0, cutoff)
    b, a = [f.b0, f.b1, f.b2], [1.0, f.a1, f.a2]
    w, h = signal.freqz(b, a, worN=[1e-6, cutoff], fs=1000.0)
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-9)  # unit DC gain
    assert abs(h[1]) == pytest.approx(1 / np.sqrt(2), abs=1e-3)  # -3 dB at the cutoff
    bb, aa = signal.butter(2, cutoff, fs=1000.0)  # same design as scipy's bilinear Butterworth
    assert np.allclose(b, bb, rtol=1e-9) and np.allclose(a, aa, rtol=1e-9)
    y = [f.apply(1.0, 2.0, -3.0)[:] for _ in range(400)]  # step response settles at the input
    assert y[-1] == pytest.approx([1.0, 2.0, -3.0], abs=1e-6)


def test_estimate_noise_statistics():
    n = EstimateNoise(np.random.default_rng(3), 1e-3, 5e-3, 0.02, 2e-3)
    e = np.array([n.step().copy() for _ in range(60000)])
    assert e[:, 0].std() == pytest.approx(5e-3, rel=0.35)  # tau 0.5 s: few independent samples
    assert e[:, 3].std() == pytest.approx(0.02, rel=0.15)
    assert e[:, 6].std() == pytest.approx(2e-3, rel=0.15)
    assert np.all(e != 0.0)


def test_log_timestamp_wraps_at_24_bits():
    toc = LogToc()
    toc.add("a.b", "float", lambda: 1.5)
    blocks = LogBlocks(toc)
    assert blocks.create(1, struct.pack("<BH", 7, 0)) == 0
    t0 = float((1 << 24) - 5)
    assert blocks.start(1, 10, t0) == 0
    (ident, payload), = blocks.due(t0 + 10)
    assert ident == 1 and payload[1:4] == struct.pack("<I", int(t0 + 10) & 0xFFFFFF)[:3]
    assert struct.unpack("<f", payload[4:8])[0] == 1.5
    assert convert(-1.7, 4) == b"\xff" and convert(300, 1) == b"\x2c"  # trunc, low byte


def test_battery_sags_under_load(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=51, controller=3)
    cf = cflib_connect(m)
    m.advance(0.2)
    rest = m.read(lambda v: v.battery.v_sensed)
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0), 3.0)
    hover, current = m.read(lambda v: (v.battery.v_sensed, v.battery.current))
    assert rest > 4.1 and 0.15 < rest - hover < 0.6  # terminal voltage sags under ~2 A
    assert 1.5 < current < 3.0


def test_unknown_port_is_ignored(mock_factory):
    m = mock_factory()
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", m.port))
    s.settimeout(30.0)  # the echo must come: a deadline
    try:
        s.send(bytes((0xA0,)) + b"\x01\x02")  # port 10: nothing listens in the firmware
        s.send(bytes((0xB3,)))  # port 11
        s.send(b"\xfc" + bytes(9))  # then an echo: the only reply
        assert recv_reply(s) == b"\xf0" + bytes(9)
        s.settimeout(0.3)  # and nothing else comes (the mock answers in order: after the echo)
        with pytest.raises(socket.timeout):
            while True:
                d = s.recv(64)
                assert d[0] >> 4 == 0  # console text is allowed, nothing else
    finally:
        s.close()
