"""`cfindi bench link`: unmodified cflib against the in-process mock over real UDP on 127.0.0.1.

Figures (each next to its target): cflib echo round trip p50/p99 (15:0 packets through
``Crazyflie.send_packet`` and a port callback, i.e. including cflib's receive thread and
dispatcher), echo packets/s with a window of 32 in flight, log throughput with all 16 blocks at
100 Hz (samples lost = timestamp gaps), cold/cached connect time, and the mock's real-time pacing
while the vehicle hovers (sim-time drift vs wall clock and the loop thread's CPU share).
"""
from __future__ import annotations

import argparse
import statistics
import struct
import tempfile
import threading
import time


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--link-duration", type=float, default=60.0,
                   help="pacing/log-throughput window [s] (default 60; --quick uses 10)")
    p.add_argument("--link-echoes", type=int, default=2000, help="echo round trips to time")


#: first byte of our echo payloads: 9 bytes like cflib's own pings (its latency callback
#: unpacks every 15:0 packet as '<Bd' and ignores headers other than its PING_HEADER 0)
_TAG = 0xBE


def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def _connect(uri: str, cache: str | None):
    from cflib.crazyflie import Crazyflie

    cf = Crazyflie(rw_cache=cache)
    ev = threading.Event()
    cf.fully_connected.add_callback(lambda _u: ev.set())
    t0 = time.perf_counter()
    cf.open_link(uri)
    if not ev.wait(10):
        cf.close_link()
        raise RuntimeError("cflib did not reach fully_connected")
    return cf, time.perf_counter() - t0


def _echo(cf, n: int) -> tuple[list[float], float]:
    from cflib.crtp.crtpstack import CRTPPacket

    got: dict[int, float] = {}
    cond = threading.Condition()

    def cb(pk):
        if pk.channel == 0 and len(pk.data) == 9 and pk.data[0] == _TAG:
            seq = struct.unpack_from("<I", pk.data, 1)[0]
            with cond:
                got[seq] = time.perf_counter()
                cond.notify_all()

    cf.add_port_callback(15, cb)
    try:
        rtts = []
        for i in range(n):  # one at a time: round-trip latency
            pk = CRTPPacket()
            pk.set_header(15, 0)
            pk.data = struct.pack("<BIxxxx", _TAG, i)
            t = time.perf_counter()
            cf.send_packet(pk)
            with cond:
                cond.wait_for(lambda: i in got, timeout=1.0)
            if i in got:
                rtts.append(got[i] - t)
        got.clear()
        base, total, window = 10**6, 20000, 32
        t0 = time.perf_counter()
        for i in range(total):  # throughput with a window of packets in flight
            with cond:
                cond.wait_for(lambda: len(got) > i - window, timeout=1.0)
            pk = CRTPPacket()
            pk.set_header(15, 0)
            pk.data = struct.pack("<BIxxxx", _TAG, base + i)
            cf.send_packet(pk)
        with cond:
            cond.wait_for(lambda: len(got) >= total, timeout=2.0)
        rate = len(got) / (time.perf_counter() - t0)
    finally:
        cf.remove_port_callback(15, cb)
    return rtts, rate


def _logs_and_pacing(m, cf, duration: float) -> dict:
    from cflib.crazyflie.log import LogConfig

    stamps: list[list[int]] = [[] for _ in range(16)]
    confs = []
    names = ["stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.roll",
             "stateEstimate.pitch", "stateEstimate.yaw"]
    for b in range(16):
        c = LogConfig(f"bench{b}", period_in_ms=10)
        for n in names:
            c.add_variable(n, "float")
        c.add_variable("motor.m1", "uint16_t")  # 6*4 + 2 = 26 bytes: a full block
        c.data_received_cb.add_callback(lambda ts, d, conf, b=b: stamps[b].append(ts))
        cf.log.add_config(c)
        confs.append(c)
    # fly: take off and hover so that the pacing is measured with the controller running
    cf.param.set_value("stabilizer.controller", 3)
    # as on the real Crazyflie: the zero setpoint of the previous close_link() holds priority
    # CRTP; notify-setpoint-stop hands the commander back to the high-level planner
    cf.commander.send_notify_setpoint_stop()
    cf.high_level_commander.takeoff(0.5, 1.5)
    deadline = time.perf_counter() + 6
    while time.perf_counter() < deadline and not m.read(lambda v: -v.x[0, 2] > 0.4):
        time.sleep(0.02)
    for c in confs:
        c.start()
    deadline = time.perf_counter() + 5
    while not all(c.started for c in confs) and time.perf_counter() < deadline:
        time.sleep(0.01)
    time.sleep(0.2)
    for s in stamps:
        s.clear()
    srv = m.server
    cpu0, wall0 = srv.cpu_time, time.perf_counter()
    sim0 = m.sim_time
    time.sleep(duration)
    sim1, wall1, cpu1 = m.sim_time, time.perf_counter(), srv.cpu_time
    flying = m.read(lambda v: bool(v.supervisor.is_flying and -v.x[0, 2] > 0.3))
    for c in confs:
        c.stop()
    received = sum(len(s) for s in stamps)
    lost = 0
    for s in stamps:
        for a, b in zip(s, s[1:]):
            lost += max(0, round((b - a) / 10) - 1)
    wall = wall1 - wall0
    return {
        "log_blocks": 16, "log_period_ms": 10, "log_samples_received": received,
        "log_samples_per_s": received / wall, "log_samples_lost": lost,
        "log_samples_lost_target": 0,
        "pacing_window_s": wall, "pacing_drift_pct": 100.0 * ((sim1 - sim0) - wall) / wall,
        "pacing_drift_target_pct": 1.0,
        "mock_cpu_share_pct": 100.0 * (cpu1 - cpu0) / wall, "mock_cpu_target_pct": 30.0,
        "vehicle_flying_during_pacing": bool(flying),
    }


def run(args: argparse.Namespace) -> dict:
    from mock import MockCrazyflie

    import cflib.crtp

    cflib.crtp.init_drivers()
    duration = getattr(args, "link_duration", 60.0)
    if getattr(args, "quick", False):
        duration = min(duration, 10.0)
    n_echo = getattr(args, "link_echoes", 2000)
    out: dict = {"note": "loopback UDP, unmodified cflib 0.1.34; noisy while other work runs"}
    with MockCrazyflie(port=0, seed=1) as m, tempfile.TemporaryDirectory() as cache:
        cf, cold = _connect(m.uri, cache)
        cf.close_link()
        cf, cached = _connect(m.uri, cache)
        out.update(connect_cold_s=cold, connect_cold_target_s=0.5, connect_cached_s=cached,
                   connect_cached_target_s=0.2)
        try:
            rtts, rate = _echo(cf, n_echo)
            out.update(echo_n=len(rtts), echo_p50_ms=1e3 * _pct(rtts, 0.5),
                       echo_p50_target_ms=0.2, echo_p99_ms=1e3 * _pct(rtts, 0.99),
                       echo_p99_target_ms=1.0, echo_mean_ms=1e3 * statistics.fmean(rtts),
                       packets_per_s=rate, packets_per_s_target=10000)
            out.update(_logs_and_pacing(m, cf, duration))
        finally:
            cf.close_link()
        out["mock_handler_errors"] = len(m.errors)
    out["pass"] = bool(
        out["connect_cold_s"] < 0.5 and out["connect_cached_s"] < 0.2
        and out["echo_p50_ms"] < 0.2 and out["echo_p99_ms"] < 1.0
        and out["packets_per_s"] >= 10000 and out["log_samples_lost"] == 0
        and abs(out["pacing_drift_pct"]) < 1.0 and out["mock_cpu_share_pct"] < 30.0)
    return out
