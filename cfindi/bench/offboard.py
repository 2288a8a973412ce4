"""`cfindi bench offboard`: timing of the offboard INDI loop against the mock over real UDP.

Flies a short offboard hover (take-off, hover, land) and reports the loop rate, the period
jitter (p99 of |period - median|), the host latency from a complete telemetry sample to the
setpoint handed to cflib (p50/p99), the outer-loop compute time and the hover error, each next to
its target (issue 5: 100 Hz, p99 jitter < 2 ms, host latency < 1 ms, hover within 5 cm).

``--offboard-mock subprocess`` (default) runs the mock in its own process, so the ground station
process contains only what it contains on a real flight; ``inprocess`` shares the interpreter
(and the GIL) with the mock, as ``cfindi demo`` does. Numbers are noisy while other jobs run.
"""
from __future__ import annotations

import argparse
import logging
import socket
import subprocess
import sys

import numpy as np

from cfindi.bench.stalls import overlaps


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--offboard-duration", type=float, default=20.0, help="hover time [s]")
    p.add_argument("--offboard-mock", choices=("subprocess", "inprocess"), default="subprocess")
    p.add_argument("--offboard-gains", default="firmware_like", help="outer-loop gain set")


def _free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _mission(hover_s: float):
    from cfindi.mission.spec import mission_from_dict

    return mission_from_dict({"mission": {"name": "bench_offboard", "mode": "offboard"}, "steps": [
        {"type": "arm"}, {"type": "takeoff", "height": 0.5, "duration": 2.0, "hold": 2.0},
        {"type": "hover", "duration": hover_s, "criteria": {"max_error": 0.05}},
        {"type": "land", "duration": 2.0}]}, source="bench")


def _jitter_excluding_stalls(t: np.ndarray | None, stalls: list[tuple[float, float]]
                             ) -> tuple[float | None, int]:
    """p99 of |period - median| [ms] over the loop periods that overlap no machine stall.

    A period that overlaps a stall seen by the probe process (which only sleeps) measures the
    machine, not the loop. The stall itself delays the next sample too, so the period right after
    a stall is also left out. Returns (jitter, number of periods left out).
    """
    if t is None or len(t) < 3:
        return None, 0
    t0, t1 = t[:-1], t[1:]
    bad = overlaps(t0, t1, stalls)
    bad[1:] |= bad[:-1].copy()
    dt = np.diff(t) * 1e3
    med = float(np.median(dt))
    keep = np.abs(dt - med)[~bad]
    return (float(np.percentile(keep, 99)) if len(keep) else None), int(bad.sum())


def run(args: argparse.Namespace) -> dict:
    from cfindi.link import Vehicle
    from cfindi.mission.runner import MissionRunner

    logging.getLogger("cflib").setLevel(logging.CRITICAL)
    hover = 6.0 if getattr(args, "quick", False) else float(getattr(args, "offboard_duration", 20.0))
    kind = getattr(args, "offboard_mock", "subprocess")
    gains = getattr(args, "offboard_gains", "firmware_like")
    proc = mock_cf = None
    if kind == "subprocess":
        port = _free_port()
        proc = subprocess.Popen([sys.executable, "-m", "mock", "--port", str(port), "--seed", "1"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        uri = f"udp://127.0.0.1:{port}"
    else:
        from mock import MockCrazyflie

        mock_cf = MockCrazyflie(port=0, seed=1)
        uri = mock_cf.uri
    from cfindi.bench.stalls import read_stalls, start_probe

    # a separate process that only sleeps: its gaps are machine stalls (cfindi/bench/stalls.py);
    # it runs for about the flight (connect, take-off 4 s, hover, land 2 s) and is waited for
    probe = start_probe(hover + 12.0, min_gap_s=0.015)
    try:
        v = Vehicle(uri, cache_dir=False)
        v.reconnect(timeout=90.0, attempt_timeout=2.0)  # the subprocess needs a few s to start
        runner = MissionRunner(_mission(hover), vehicle=v, gains=gains)
        rep = runner.run()
        v.close()
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(10)
        if mock_cf is not None:
            mock_cf.stop()
    stalls = read_stalls(probe, timeout=60.0)
    lp = rep.loop
    own_jitter, n_excl = _jitter_excluding_stalls(runner.loop_step_times, stalls)
    hover_err = next((r.value for s in rep.steps if s.type == "hover" for r in s.results), None)
    return {
        "mock": kind, "gains": gains, "hover_s": hover, "status": rep.status,
        "loop_rate_hz": {"value": lp.get("rate_hz"), "target": 100.0},
        "jitter_p99_ms": {"value": lp.get("jitter_p99_ms"), "target": "< 2"},
        "jitter_p99_ms_excluding_machine_stalls": {"value": own_jitter, "target": "< 2"},
        "periods_overlapping_machine_stalls": n_excl,
        "probe_process_stalls_over_15ms": len(stalls),
        "vehicle_log_jitter_p99_ms": {"value": lp.get("cf_jitter_p99_ms")},
        "latency_p50_ms": {"value": lp.get("latency_p50_ms")},
        "latency_p99_ms": {"value": lp.get("latency_p99_ms"), "target": "< 1"},
        "compute_p99_ms": {"value": lp.get("compute_p99_ms")},
        "missed_periods": lp.get("missed"), "steps": lp.get("steps"),
        "hover_max_error_m": {"value": hover_err, "target": "< 0.05"},
        "link": {k: rep.link.get(k) for k in ("rx_rate_hz", "tx_rate_hz", "latency_p95_ms")},
        "note": "loop rate/jitter are paced by the mock's 100 Hz log stream as received; "
                "latency = sample complete on the cflib thread -> setpoint handed to cflib",
    }
