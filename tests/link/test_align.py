"""Cross-block alignment on the Crazyflie timestamp, 24-bit wrap, ring buffer, signals."""
from __future__ import annotations

import threading

import numpy as np

from cfindi.link.align import WRAP_MS, BlockAligner, TimestampUnwrapper
from cfindi.link.events import Signal
from cfindi.link.ring import RingBuffer


def test_unwrapper_continues_across_the_24bit_wrap():
    u = TimestampUnwrapper()
    assert u(WRAP_MS - 10) == (WRAP_MS - 10) / 1000
    assert u(5) == (WRAP_MS + 5) / 1000
    assert u(15) == (WRAP_MS + 15) / 1000


def test_blocks_with_phase_offset_merge_into_one_frame():
    al = BlockAligner(2, tolerance_s=0.005, horizon_s=0.04)
    out = []
    for k in range(5):
        t = 1.0 + 0.01 * k
        assert al.push(0, t, {"a": k}) is None
        out.append(al.push(1, t + 0.003, {"b": 10 * k}))
    assert [o[1] for o in out] == [{"a": k, "b": 10 * k} for k in range(5)]
    assert np.allclose([o[0] for o in out], [1.003 + 0.01 * k for k in range(5)])
    assert al.dropped == 0 and abs(al.max_skew_s - 0.003) < 1e-9


def test_lost_packet_drops_only_its_frame():
    al = BlockAligner(2, tolerance_s=0.005, horizon_s=0.04)
    frames = []
    for k in range(6):
        t = 0.01 * k
        r = al.push(0, t, {"a": k})
        if k != 2:  # block 1 packet of frame 2 lost
            r = al.push(1, t + 0.002, {"b": k})
        if r:
            frames.append(r[1]["a"])
    assert frames == [0, 1, 3, 4, 5]
    assert al.dropped == 1


def test_ring_buffer_keeps_newest_in_order():
    rb = RingBuffer(4, ["x"])
    for k in range(10):
        rb.append(k * 0.01, k, [k])
    snap = rb.snapshot()
    assert snap.shape == (4, 3) and list(snap[:, 2]) == [6, 7, 8, 9]
    assert rb.total == 10 and len(rb) == 4
    t, v = rb.column("x", last=2)
    assert list(v) == [8, 9]


def test_signal_survives_raising_subscriber_and_concurrent_disconnect():
    sig: Signal[int] = Signal("t")
    got = []
    sig.connect(lambda x: 1 / 0)
    sig.connect(got.append)

    def churn():
        for _ in range(1000):
            cb = sig.connect(lambda x: None)
            sig.disconnect(cb)

    th = threading.Thread(target=churn)
    th.start()
    for k in range(1000):
        sig.emit(k)
    th.join()
    assert got == list(range(1000))


def test_signal_first_subscriber_runs_before_earlier_ones():
    sig: Signal[int] = Signal("t")
    order: list[str] = []
    sig.connect(lambda x: order.append("recorder"))
    sig.connect(lambda x: order.append("display"))
    sig.connect(lambda x: order.append("control"), first=True)
    sig.emit(1)
    assert order == ["control", "recorder", "display"]
