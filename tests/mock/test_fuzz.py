"""Malformed, truncated and random packets never crash the mock or corrupt its state."""
from __future__ import annotations

import math
import random
import socket
import struct

import numpy as np

from cfindi.mock import crtp
from cfindi.mock.core import Core
from cfindi.mock.logblocks import LOG_MAX_BLOCKS, LOG_MAX_OPS
from cfindi.mock.vehicle import VehicleOptions
from tests.mock.conftest import close, connect, wait_until

_PORTS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15)


def _random_packet(rng: random.Random) -> crtp.Packet:
    port = rng.choice(_PORTS)
    ch = rng.randrange(4)
    kind = rng.random()
    if kind < 0.3:  # structured: a known command byte followed by garbage of random length
        data = bytes((rng.randrange(16),)) + rng.randbytes(rng.randrange(0, 30))
    elif kind < 0.5:  # truncated versions of plausible packets
        data = bytes((rng.choice((2, 3, 6, 7, 8, 10, 12)),)) + rng.randbytes(rng.randrange(0, 8))
    elif kind < 0.6:  # NaN/inf floats
        data = bytes((rng.randrange(12),)) + struct.pack("<4f", math.nan, math.inf, -math.inf, 1e38)
    else:
        data = rng.randbytes(rng.randrange(0, 31))
    return crtp.Packet(port, ch, data)


def test_core_fuzz_invariants():
    core = Core(VehicleOptions(seed=1))
    log_crc, param_crc = core.log_toc.crc, core.param_toc.crc
    n_log, n_param = len(core.log_toc.entries), len(core.param_toc.entries)
    rng = random.Random(1234)
    replies: list[tuple[int, int, bytes]] = []
    out = lambda p, c, d: replies.append((p, c, d))  # noqa: E731
    for i in range(20000):
        core.dispatch(_random_packet(rng), out)
        if i % 50 == 0:
            core.step()
    for _ in range(500):
        core.step()
    # TOCs unchanged, limits held, every reply fits a CRTP packet
    assert (core.log_toc.crc, core.param_toc.crc) == (log_crc, param_crc)
    assert (len(core.log_toc.entries), len(core.param_toc.entries)) == (n_log, n_param)
    assert len(core.logs.blocks) <= LOG_MAX_BLOCKS and core.logs.n_ops <= LOG_MAX_OPS
    assert all(len(d) <= crtp.MAX_PAYLOAD for _, _, d in replies)
    # every param holds a value of its C type (coerced) and the plant state is finite
    for e in core.param_toc.entries:
        assert isinstance(e.value, float if e.ctype in ("float", "double", "FP16") else int)
        e.pack()  # packable at its exact size
    assert np.all(np.isfinite(core.vehicle.x))
    # log replies always carry [cmd, id, status] with a status cflib knows
    for p, c, d in replies:
        if p == 5 and c == 1:
            assert len(d) == 3 and d[2] in (0, 2, 7, 8, 12, 17)


def test_param_reads_exact_length_one_reply_each():
    core = Core()
    for e in core.param_toc.entries:
        replies = []
        core.dispatch(crtp.Packet(2, 1, struct.pack("<H", e.ident)),
                      lambda p, c, d: replies.append(d))
        assert len(replies) == 1 and len(replies[0]) == 3 + struct.calcsize(e.fmt)


def test_udp_garbage_then_cflib_still_connects(mock_factory):
    # real-time clock: a "max" mock in this process holds the GIL between its 50-step chunks and
    # slows an in-process cflib connect ~10x (2-3 s measured), past the timeout under CI load
    m = mock_factory()
    rng = random.Random(7)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sent = 0
        while sent < 3000:
            n = rng.choice((0, 1, 2, 5, 31, 40, 64))
            d = rng.randbytes(n)
            if d and d[0] >> 4 == 2 and d[0] & 3 in (2, 3):
                continue  # a well-formed write to sim.silentMs/lossIn may legitimately cut the
                # link: param writes are fuzzed in test_core_fuzz_invariants instead
            s.sendto(d, ("127.0.0.1", m.port))
            sent += 1
    finally:
        s.close()
    # the garbage reached the vehicle (localhost UDP may drop part of a 3000-datagram burst)
    assert wait_until(lambda: m.server.rx_count >= 300)
    cf = connect(m.uri)
    try:
        assert cf.param.get_value("deck.bcFlow2") == "1"
    finally:
        close(cf, m)
    assert m.errors == []
