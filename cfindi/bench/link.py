"""`cfindi bench link`: unmodified cflib against the mock over real UDP on 127.0.0.1.

The mock runs as ``python -m cfindi.mock`` in its own process (``--link-mode subprocess``, default: as
a Crazyflie is a separate device) or in this process (``inprocess``: cflib then shares the GIL
with it). Figures (each next to its target): cold/cached connect time, cflib echo round trip
p50/p99 (15:0 packets through ``Crazyflie.send_packet`` and a port callback, i.e. including
cflib's receive thread and dispatcher), echo packets/s with 32 in flight, log throughput with
all 16 blocks of 26 bytes at 100 Hz (samples lost = timestamp gaps), and, while the vehicle
hovers under the firmware INDI, the real-time pacing (drift of the logged ``sim.t`` against the
wall clock) and the mock's CPU share (whole process from /proc, or the loop thread in-process).
"""
from __future__ import annotations

import argparse
import os
import statistics
import struct
import tempfile
import threading
import time


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--link-duration", type=float, default=60.0,
                   help="pacing/log-throughput window [s] (default 60; --quick uses 10)")
    p.add_argument("--link-echoes", type=int, default=2000, help="echo round trips to time")
    p.add_argument("--link-mode", choices=("subprocess", "inprocess"), default="subprocess",
                   help="mock in its own process (as `cfindi mock`, default) or in this one "
                        "(shares the GIL with cflib)")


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


BURST_PACKETS = 5000  #: back-to-back echoes, as cflib's own link bandwidth test sends them


def _burst(cf, n: int = BURST_PACKETS, settle_s: float = 2.0) -> dict:
    """Send ``n`` echo packets back to back through cflib (no window) and count the echoes.

    Over the radio none is lost (the Crazyradio's send queue blocks the sender); over UDP a
    receive buffer that overflows on either side loses them."""
    from cflib.crtp.crtpstack import CRTPPacket

    got: set[int] = set()
    cond = threading.Condition()
    base = 2 * 10**6

    def cb(pk):
        if pk.channel == 0 and len(pk.data) == 9 and pk.data[0] == _TAG:
            with cond:
                got.add(struct.unpack_from("<I", pk.data, 1)[0] - base)
                cond.notify_all()

    cf.add_port_callback(15, cb)
    try:
        t0 = time.perf_counter()
        for i in range(n):
            pk = CRTPPacket()
            pk.set_header(15, 0)
            pk.data = struct.pack("<BIxxxx", _TAG, base + i)
            cf.send_packet(pk)
        with cond:
            cond.wait_for(lambda: len(got) >= n, timeout=settle_s + n * 1e-3)
        dt = time.perf_counter() - t0
    finally:
        cf.remove_port_callback(15, cb)
    return {"burst_sent": n, "burst_received": len(got),
            "burst_delivery_pct": 100.0 * len(got) / n, "burst_delivery_target_pct": 100.0,
            "burst_s": dt}


class _InProcess:
    """The mock in this process (cflib shares the GIL with it)."""

    mode = "inprocess"

    def __init__(self) -> None:
        from cfindi.mock import MockCrazyflie

        self.m = MockCrazyflie(port=0, seed=1)
        self.uri = self.m.uri

    def cpu_s(self) -> float:
        return self.m.server.cpu_time  # the loop thread's CPU time

    def errors(self) -> int:
        return self.m.server.error_count

    @property
    def tx_dropped(self) -> int:
        return self.m.server.tx_dropped

    def stop(self) -> None:
        self.m.stop()


class _Subprocess:
    """``python -m cfindi.mock`` in its own process, as the CLI runs it (a separate device)."""

    mode = "subprocess"

    def __init__(self) -> None:
        import subprocess
        import sys

        self.p = subprocess.Popen([sys.executable, "-m", "cfindi.mock", "--port", "0", "--seed", "1"],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.p.stdout.readline().strip()
        if not line.startswith("udp://"):
            self.p.kill()
            raise RuntimeError(f"mock did not start: {line!r} {self.p.stderr.read()[:500]}")
        self.uri = line

    def cpu_s(self) -> float | None:
        """utime + stime of the whole mock process (Linux /proc), else None."""
        try:
            with open(f"/proc/{self.p.pid}/stat", encoding="ascii") as fh:
                f = fh.read().rsplit(")", 1)[1].split()
            return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
        except (OSError, ValueError, IndexError):
            return None

    def errors(self) -> int | None:
        """Handler errors the mock reports on stderr when it stops (None before stop)."""
        return self._errors

    _errors: int | None = None
    tx_dropped: int | None = None

    def stop(self) -> None:
        self.p.terminate()  # SIGTERM: the CLI stops cleanly and reports handler errors
        try:
            _, err = self.p.communicate(timeout=10)
        except Exception:  # noqa: BLE001
            self.p.kill()
            return
        n = 0
        for line in err.splitlines():
            if "tx dropped by the OS" in line:  # "URI: rx A tx B datagrams, C tx dropped ..., D handler"
                words = line.split()
                self.tx_dropped = int(words[words.index("dropped") - 2])
                n += int(words[words.index("handler") - 1])
        self._errors = n


def _udp_rcvbuf_errors() -> int | None:
    """System-wide UDP receive-buffer overflows (Linux /proc/net/snmp), for diagnosing loss."""
    try:
        with open("/proc/net/snmp", encoding="ascii") as fh:
            rows = [line.split() for line in fh if line.startswith("Udp:")]
        return int(rows[1][rows[0].index("RcvbufErrors")])
    except (OSError, ValueError, IndexError):
        return None


def _logs_and_pacing(host, cf, duration: float) -> dict:
    """All 16 blocks (26 B) at 100 Hz while hovering under INDI; block 0 carries sim.t and
    sim.z, so drift and flight are measured from the mock's own log data."""
    from cflib.crazyflie.log import LogConfig

    stamps: list[list[int]] = [[] for _ in range(16)]
    sim_t: list[tuple[float, float, float]] = []  # (wall, sim.t, sim.z)
    confs = []
    names = ["stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.roll",
             "stateEstimate.pitch", "stateEstimate.yaw"]
    for b in range(16):
        c = LogConfig(f"bench{b}", period_in_ms=10)
        for n in (["sim.t", "sim.z"] + names[2:]) if b == 0 else names:
            c.add_variable(n, "float")
        c.add_variable("motor.m1", "uint16_t")  # 6*4 + 2 = 26 bytes: a full block
        c.data_received_cb.add_callback(lambda ts, d, conf, b=b: stamps[b].append(ts))
        confs.append(c)
    confs[0].data_received_cb.add_callback(
        lambda ts, d, conf: sim_t.append((time.perf_counter(), d["sim.t"], d["sim.z"])))
    for c in confs:
        cf.log.add_config(c)
    # fly: take off and hover so that the pacing is measured with the controller running
    cf.param.set_value("stabilizer.controller", 3)
    # as on the real Crazyflie: the zero setpoint of the previous close_link() holds priority
    # CRTP; notify-setpoint-stop hands the commander back to the high-level planner
    cf.commander.send_notify_setpoint_stop()
    cf.high_level_commander.takeoff(0.5, 1.5)
    for c in confs:
        c.start()
    deadline = time.perf_counter() + 8
    while time.perf_counter() < deadline and not (sim_t and sim_t[-1][2] > 0.4):
        time.sleep(0.02)
    for st in stamps:
        st.clear()
    sim_t.clear()
    rb0, cpu0, wall0 = _udp_rcvbuf_errors(), host.cpu_s(), time.perf_counter()
    time.sleep(duration)
    cpu1, wall1, rb1 = host.cpu_s(), time.perf_counter(), _udp_rcvbuf_errors()
    for c in confs:
        c.stop()
    window = [x for x in sim_t if x[0] <= wall1]
    received = sum(len(st) for st in stamps)
    lost = 0
    for st in stamps:
        for a, b in zip(st, st[1:]):
            lost += max(0, round((b - a) / 10) - 1)
    wall = wall1 - wall0
    (w0, s0, _), (w1, s1, z1) = window[0], window[-1]
    return {
        "log_blocks": 16, "log_period_ms": 10, "log_samples_received": received,
        "log_samples_per_s": received / wall, "log_samples_lost": lost,
        "log_samples_lost_target": 0,
        "udp_rcvbuf_errors_system_wide": None if rb0 is None or rb1 is None else rb1 - rb0,
        "pacing_window_s": wall,
        "pacing_drift_pct": 100.0 * ((s1 - s0) - (w1 - w0)) / (w1 - w0),
        "pacing_drift_target_pct": 1.0,
        "mock_cpu_share_pct": None if cpu0 is None or cpu1 is None
        else 100.0 * (cpu1 - cpu0) / wall,
        "mock_cpu_target_pct": 30.0,
        "vehicle_flying_during_pacing": bool(min(x[2] for x in window) > 0.3),
    }


def run(args: argparse.Namespace) -> dict:
    from cfindi.link.backend import init_drivers

    init_drivers()  # as the ground station opens links (with its UDP receive-buffer patch)
    duration = getattr(args, "link_duration", 60.0)
    if getattr(args, "quick", False):
        duration = min(duration, 10.0)
    n_echo = getattr(args, "link_echoes", 2000)
    mode = getattr(args, "link_mode", "subprocess")
    out: dict = {"note": "loopback UDP, unmodified cflib 0.1.34; noisy while other work runs",
                 "mock_mode": mode}
    host = _Subprocess() if mode == "subprocess" else _InProcess()
    try:
        with tempfile.TemporaryDirectory() as cache:
            cf, cold = _connect(host.uri, cache)
            cf.close_link()
            cf, cached = _connect(host.uri, cache)
            out.update(connect_cold_s=cold, connect_cold_target_s=0.5, connect_cached_s=cached,
                       connect_cached_target_s=0.2)
            try:
                rtts, rate = _echo(cf, n_echo)
                out.update(echo_n=len(rtts), echo_p50_ms=1e3 * _pct(rtts, 0.5),
                           echo_p50_target_ms=0.2, echo_p99_ms=1e3 * _pct(rtts, 0.99),
                           echo_p99_target_ms=1.0, echo_mean_ms=1e3 * statistics.fmean(rtts),
                           packets_per_s=rate, packets_per_s_target=10000)
                out.update(_burst(cf))
                out.update(_logs_and_pacing(host, cf, duration))
            finally:
                cf.close_link()
    finally:
        host.stop()
    out["mock_handler_errors"] = host.errors()
    out["mock_tx_dropped_by_os"] = host.tx_dropped  # mock-side send failures (whole run)
    cpu = out.get("mock_cpu_share_pct")
    out["pass"] = bool(
        out["connect_cold_s"] < 0.5 and out["connect_cached_s"] < 0.2
        and out["echo_p50_ms"] < 0.2 and out["echo_p99_ms"] < 1.0
        and out["packets_per_s"] >= 10000 and out["log_samples_lost"] == 0
        and out["burst_received"] == out["burst_sent"]
        and abs(out["pacing_drift_pct"]) < 1.0 and (cpu is None or cpu < 30.0)
        and out["vehicle_flying_during_pacing"])
    return out
