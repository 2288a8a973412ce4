"""Ring buffer and telemetry store: ordering, wrap-around, windows, thread safety."""
from __future__ import annotations

import threading

import numpy as np
import pytest

from cfindi.ui.viewmodels import RingBuffer, TelemetryStore


def test_ring_buffer_keeps_newest_in_order_after_wrap():
    rb = RingBuffer(5)
    for i in range(12):
        rb.append(float(i), 10.0 * i)
    t, v = rb.snapshot()
    assert t.tolist() == [7, 8, 9, 10, 11]
    assert v[:, 0].tolist() == [70, 80, 90, 100, 110]
    assert len(rb) == 5 and rb.total == 12
    assert rb.latest()[0] == 11.0


def test_ring_buffer_extend_matches_append_and_window():
    a, b = RingBuffer(7, width=2), RingBuffer(7, width=2)
    t = np.arange(20.0)
    vals = np.stack([t, -t], axis=1)
    for i in range(20):
        a.append(t[i], vals[i])
    b.extend(t[:3], vals[:3])
    b.extend(t[3:], vals[3:])
    ta, va = a.snapshot()
    tb, vb = b.snapshot()
    np.testing.assert_array_equal(ta, tb)
    np.testing.assert_array_equal(va, vb)
    tw, vw = b.snapshot(t_min=16.5)
    assert tw.tolist() == [17, 18, 19] and vw[:, 1].tolist() == [-17, -18, -19]


def test_ring_buffer_rejects_bad_shapes():
    with pytest.raises(ValueError):
        RingBuffer(0)
    rb = RingBuffer(4, width=2)
    with pytest.raises(ValueError):
        rb.extend(np.arange(3.0), np.zeros((3, 3)))


def test_store_window_latest_and_value_at():
    st = TelemetryStore(seconds=10, rate_hz=100)
    t = np.arange(0, 20, 0.01)
    st.push_many("stateEstimate.z", t, np.sin(t))
    tw, yw = st.window("stateEstimate.z", seconds=2.0)
    assert tw[0] >= t[-1] - 2.0 - 1e-9 and abs(tw[-1] - t[-1]) < 1e-12
    assert len(tw) == pytest.approx(201, abs=1)
    assert st.latest("stateEstimate.z") == pytest.approx(np.sin(t[-1]))
    assert st.value_at("stateEstimate.z", 15.004) == pytest.approx(np.sin(15.0), abs=1e-9)
    assert st.window("nope")[0].size == 0 and st.latest("nope") is None
    assert st.capacity == 1000  # 10 s at 100 Hz: older samples fell out
    assert st.window("stateEstimate.z")[0][0] == pytest.approx(t[-1000])


def test_store_concurrent_producer_never_gives_torn_snapshots():
    st = TelemetryStore(seconds=2, rate_hz=100)
    stop = threading.Event()

    def produce():
        i = 0
        while not stop.is_set() and i < 200_000:
            st.push(i * 0.01, {"a": i * 0.01, "b": -i * 0.01})  # value == time: checkable
            i += 1

    th = threading.Thread(target=produce)
    th.start()
    try:
        for _ in range(300):
            t, y = st.window("a", seconds=1.0)
            assert np.array_equal(t, y)
            assert np.all(np.diff(t) > 0)
    finally:
        stop.set()
        th.join(5)
    assert not th.is_alive()
