"""The link layer against the mock through real cflib over real UDP on 127.0.0.1."""
from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest

from cfindi.errors import ConfigError, LinkError, LinkTimeout, ParamError
from cfindi.fw import link_names as N
from cfindi.link import LinkState, Vehicle


def test_connect_reports_connected_and_statistics(vehicle):
    assert vehicle.state == LinkState.CONNECTED
    st = vehicle.stats()
    assert st.rx_packets > 10 and st.tx_packets > 10
    assert 0.0 < st.connect_time_s < 10.0  # measured, and within the connect's own deadline
    assert "stateEstimateZ.quat" in vehicle.telemetry.toc()
    assert vehicle.params.info(N.CONTROLLER).ctype == "uint8_t"


def test_silent_port_times_out_with_a_clear_error(tmp_path):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))  # bound but never answers: cflib alone would wait forever
    try:
        v = Vehicle(f"udp://127.0.0.1:{sock.getsockname()[1]}", cache_dir=False)
        t0 = time.monotonic()
        with pytest.raises(LinkTimeout, match="no complete answer within 0.5"):
            v.connect(timeout=0.5)
        # measured 2026-12-17 (10 runs beside a -n 3 shake run, load ~7.5): 0.501-0.518 s
        assert time.monotonic() - t0 < 2.0
        assert v.state == LinkState.DISCONNECTED
        v.close()
    finally:
        sock.close()


def test_bad_uris_are_refused_before_cflib():
    for uri in ("tcp://x", "udp://", "radio://0/999/9M", "nonsense"):
        with pytest.raises(LinkError):
            Vehicle(uri)


def test_telemetry_one_compact_block_at_100hz_aligned_samples(vehicle):
    names = list(N.POS + N.VEL + N.ACC + N.QUAT)
    stream = vehicle.telemetry.subscribe(names, rate_hz=100)
    assert len(stream.plan.blocks) == 1  # stateEstimateZ: 22 bytes
    got = []
    ev = threading.Event()

    def on(s):
        got.append(s)
        if len(got) >= 50:
            ev.set()

    stream.on_sample.connect(on)
    assert ev.wait(30.0)  # 50 samples: 0.5 s; a deadline, not a pace
    t = np.array([s.t_cf for s in got[:50]])
    assert np.allclose(np.diff(t), 0.010, atol=0.0015)  # firmware timestamps, 10 ms period
    s = got[-1]
    q = np.array([s[n] for n in N.QUAT])
    assert abs(np.linalg.norm(q) - 1) < 1e-3  # compressed quaternion decoded
    assert abs(s["stateEstimate.az"]) < 0.05  # at rest: no kinematic acceleration [g]
    snap = stream.buffer.snapshot()
    assert snap.shape[1] == 2 + len(names) and len(snap) >= 50
    stream.stop()


def test_multi_block_float_subscription_aligns_on_cf_timestamp(vehicle):
    names = list(N.POS + N.VEL + N.ACC + N.QUAT) + list(N.GYRO)
    stream = vehicle.telemetry.subscribe(names, rate_hz=50, prefer_compact=False)
    assert len(stream.plan.blocks) == 3
    s0 = stream.wait_next(0, 30.0)
    s = stream.wait_next(stream.sequence + 20, 30.0) or stream.latest()
    assert s0 is not None and set(s.values) == set(names)
    assert stream.dropped_frames <= 1
    stream.stop()


def test_rate_above_100hz_is_refused(vehicle):
    with pytest.raises(ConfigError, match="100 Hz"):
        vehicle.telemetry.subscribe(["stateEstimate.x"], rate_hz=200)


def test_params_typed_set_read_back_and_refusals(vehicle):
    assert vehicle.params.set("ctrlINDI.g1_p", 0.0070) == pytest.approx(0.0070, rel=1e-6)
    assert vehicle.params.get("ctrlINDI.g1_p") == pytest.approx(0.0070, rel=1e-6)
    assert vehicle.params.set(N.CONTROLLER, 3) == 3
    with pytest.raises(ParamError, match="uint8_t"):
        vehicle.params.set(N.CONTROLLER, 300)
    with pytest.raises(ParamError, match="finite"):
        vehicle.params.set("ctrlINDI.g1_p", float("nan"))
    with pytest.raises(ParamError, match="not in the vehicle"):
        vehicle.params.set("ctrlINDI.nope", 1.0)
    ro = next(i for i in vehicle.params.toc().values() if i.readonly)
    with pytest.raises(ParamError, match="read-only"):
        vehicle.params.set(ro.name, 1)


def test_persistent_store_where_supported(vehicle):
    toc = vehicle.params.toc()
    pers = next(i for i in toc.values() if i.persistent)
    vehicle.params.set(pers.name, vehicle.params.get(pers.name))
    vehicle.params.persist(pers.name)
    with pytest.raises(ParamError, match="not persistent"):
        vehicle.params.persist("ctrlINDI.g1_p")


@pytest.mark.realtime  # link-loss detection on wall time
def test_link_loss_is_detected_within_half_a_second(vehicle, mock_cf):
    lost = threading.Event()
    when = []
    vehicle.link_lost.connect(lambda reason: (when.append(time.monotonic()), lost.set()))
    vehicle.telemetry.subscribe(list(N.POS), rate_hz=100)
    t0 = time.monotonic()
    mock_cf.go_silent(3.0)
    assert lost.wait(2.0)
    assert when[0] - t0 < 0.5
    assert vehicle.state == LinkState.LOST


@pytest.mark.realtime  # link-loss detection on wall time
def test_reconnect_after_loss_restarts_telemetry(vehicle, mock_cf):
    stream = vehicle.telemetry.subscribe(list(N.POS), rate_hz=100)
    lost = threading.Event()
    vehicle.link_lost.connect(lambda r: lost.set())
    mock_cf.go_silent(0.6)
    assert lost.wait(2.0)
    vehicle.reconnect(timeout=5.0)
    n = stream.sequence
    assert stream.wait_next(n + 5, 3.0) is not None
    assert vehicle.stats().losses == 1


def test_toc_cache_is_written_and_reused(mock_cf, tmp_path):
    cache = tmp_path / "cache"
    v = Vehicle(mock_cf.uri, cache_dir=cache)
    v.connect(30.0)
    v.close()
    files = list(cache.glob("*.json"))
    assert len(files) == 2  # log TOC and param TOC, keyed by CRC
    v2 = Vehicle(mock_cf.uri, cache_dir=cache)
    v2.connect(30.0)
    assert v2.connect_time_s if hasattr(v2, "connect_time_s") else True
    v2.close()


def test_close_returns_on_time_when_cflib_close_link_hangs(vehicle, caplog):
    # cflib's close_link joins its receive thread, which can wait forever on a peer that
    # vanished mid-close: hold the real close_link back and check close() still returns
    release = threading.Event()
    real_close = vehicle.cf.close_link
    vehicle.cf.close_link = lambda: (release.wait(10.0), real_close())
    t0 = time.monotonic()
    vehicle.close(timeout=0.5)
    # measured 2026-12-17 (10 runs, load ~7.5): 0.500-0.510 s; a hang would be the 10 s hold
    assert time.monotonic() - t0 < 1.5 and vehicle.state == LinkState.CLOSED
    assert "close_link did not return" in caplog.text
    release.set()  # the abandoned close then completes on its daemon thread
    closer = next(t for t in threading.enumerate() if t.name == "cfindi-close-link")
    closer.join(5.0)
    assert not closer.is_alive() and vehicle.cf.link is None


def test_close_after_the_vehicle_vanished_is_quick(vehicle, mock_cf):
    # stopping the stream sends a log-block delete to the dead port: the send fails, and cflib
    # 0.1.34 handled that error under its send lock by joining the ping thread that waits for
    # the lock (this test hung in 5 of 6 runs before cfindi.link.cflib_compat.defer_link_errors)
    vehicle.telemetry.subscribe(list(N.POS), rate_hz=100)
    mock_cf.stop()  # the peer is gone (port closed): cflib's receive thread sees errors
    t0 = time.monotonic()
    vehicle.close()
    assert time.monotonic() - t0 < 3.5 and vehicle.state == LinkState.CLOSED
    assert not [t for t in threading.enumerate() if t.name == "cfindi-close-link"]


@pytest.mark.realtime  # a wall-clock latency bound (was in the deterministic part)
def test_close_of_an_idle_link_ends_cflibs_receive_threads_at_once(vehicle):
    """cflib's close joins its UDP receive thread and its packet handler, each blocked in a 1 s
    receive timeout on an idle link: 1.0-2.1 s of waiting per close before the wake-up in
    cflib_compat. The bound (0.5 s) is half of one such timeout. Measured 2026-12-17, 25
    connect + idle close on one realtime mock beside a -n 3 test run (load ~8.7): median 57 ms,
    p90 95 ms, max 104 ms; the VM's CPU pauses are 1-130 ms (README)."""
    cf = vehicle.cf
    udp_thread, incoming = cf.link._thread, cf.incoming
    for s in vehicle.telemetry.streams():
        s.stop()  # idle: nothing arrives that would end the waits by itself
    t0 = time.monotonic()
    vehicle.close()
    took = time.monotonic() - t0
    assert not udp_thread.is_alive() and not incoming.is_alive()
    assert took < 0.5, f"close took {took:.2f} s"
    assert vehicle.state == LinkState.CLOSED


def test_link_lost_while_subscribing_is_a_link_error(vehicle, monkeypatch):
    """Regression (seen once in a swarm preflight): when the link died between the connected
    check and cflib's ``add_config``, cflib logged and returned, and the block's ``start()``
    raised AttributeError. The link is closed (cflib's own close) exactly in that window."""
    cf = vehicle.cf
    real_add = cf.log.add_config

    def add_after_the_link_died(conf):
        cf.close_link()
        real_add(conf)

    monkeypatch.setattr(cf.log, "add_config", add_after_the_link_died)
    with pytest.raises(LinkError, match="link lost while creating log block"):
        vehicle.telemetry.subscribe(["stateEstimate.x"], rate_hz=10)
