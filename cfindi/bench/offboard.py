"""`cfindi bench offboard`: timing of the offboard INDI loop against the mock over real UDP.

Flies a short offboard hover (take-off, hover, land) and reports the loop rate, the period
jitter (p99 of |period - median|), the host latency from a complete telemetry sample to the
setpoint handed to cflib (p50/p99), the outer-loop compute time and the hover error, each next to
its target (docs/link-missions.md: 100 Hz, p99 jitter < 2 ms, host latency < 1 ms, hover within 5 cm).

The mock records when it sent every log packet, so the loop period splits into the vehicle's
pacing and what the link + ground station add (:mod:`cfindi.bench.offboard_timing`); one
machine-stall probe per CPU (:mod:`cfindi.bench.stalls`) marks the periods a paused virtual CPU
spoiled. ``--offboard-mock subprocess`` (default) runs the mock in its own process pinned to
the first CPU and this process on the last (a vehicle and a ground station do not share a CPU);
``inprocess`` shares the interpreter (and the GIL) with the mock, as ``cfindi demo`` does.
"""
from __future__ import annotations

import argparse
import logging

import numpy as np


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--offboard-duration", type=float, default=20.0, help="hover time [s]")
    p.add_argument("--offboard-mock", choices=("subprocess", "inprocess"), default="subprocess")
    p.add_argument("--offboard-gains", default="firmware_like", help="outer-loop gain set")
    p.add_argument("--offboard-no-pin", action="store_true",
                   help="do not pin the mock and the ground station to separate CPUs")
    p.add_argument("--offboard-dump", metavar="NPZ", default=None,
                   help="also save the raw timing (steps, vehicle sends, machine stalls) to NPZ")
    p.add_argument("--offboard-rt", type=int, default=20, metavar="PRIO",
                   help="SCHED_FIFO priority of the mock process where permitted, as a "
                        "vehicle's firmware is hard real-time (0: normal scheduling). The ground "
                        "station stays SCHED_OTHER: FIFO threads of one priority starve cflib's")


def _mission(hover_s: float):
    from cfindi.mission.spec import mission_from_dict

    return mission_from_dict({"mission": {"name": "bench_offboard", "mode": "offboard"}, "steps": [
        {"type": "arm"}, {"type": "takeoff", "height": 0.5, "duration": 2.0, "hold": 2.0},
        {"type": "hover", "duration": hover_s, "criteria": {"max_error": 0.05}},
        {"type": "land", "duration": 2.0}]}, source="bench")


def run(args: argparse.Namespace) -> dict:
    from cfindi.bench.offboard_timing import breakdown, match_sends
    from cfindi.bench.stalls import cpus, pin, read_report, set_realtime, start_probe
    from cfindi.link import Vehicle
    from cfindi.mission.runner import MissionRunner

    logging.getLogger("cflib").setLevel(logging.CRITICAL)
    hover = 6.0 if getattr(args, "quick", False) else float(getattr(args, "offboard_duration", 20.0))
    kind = getattr(args, "offboard_mock", "subprocess")
    gains = getattr(args, "offboard_gains", "firmware_like")
    cpu_list = cpus()
    rt = int(getattr(args, "offboard_rt", 0) or 0)
    rt_ok = True
    pinned = (kind == "subprocess" and not getattr(args, "offboard_no_pin", False)
              and len(cpu_list) >= 2 and cpu_list[0] >= 0)
    host = mock_cf = None
    if kind == "subprocess":
        from cfindi.reliability.mockhost import MockHost

        host = MockHost(seed=1)
        uri = host.uri
        if pinned:
            pin(host.pid, cpu_list[0])
        if rt:
            rt_ok = set_realtime(host.pid, rt)
        host.request("log_sends_start")
    else:
        from cfindi.mock import MockCrazyflie

        mock_cf = MockCrazyflie(port=0, seed=1)
        rt_ok = False  # the mock shares this process
        mock_cf.server.call(mock_cf.server.record_log_sends)
        uri = mock_cf.uri
    if pinned:
        pin(0, cpu_list[-1])
    # one process per CPU that only sleeps: its gaps are machine stalls (cfindi/bench/stalls.py);
    # it runs for about the flight (connect, take-off 4 s, hover, land 2 s) and is waited for
    probes = start_probe(hover + 12.0, cpu_list=cpu_list)
    try:
        v = Vehicle(uri, cache_dir=False)
        v.reconnect(timeout=90.0, attempt_timeout=2.0)
        runner = MissionRunner(_mission(hover), vehicle=v, gains=gains)
        rep = runner.run()
        timing = runner.flight.ctrl.timing() if runner.flight is not None else np.zeros((0, 4))
        v.close()
        if host is not None:
            sends = np.array(host.request("log_sends", timeout=60.0), dtype=float).reshape(-1, 3)
        else:
            sends = np.array(mock_cf.server.call(lambda: list(mock_cf.server.log_sends or ())),
                             dtype=float).reshape(-1, 3)
    finally:
        if pinned:
            pin(0, set(cpu_list))
        if host is not None:
            host.close()
        if mock_cf is not None:
            mock_cf.stop()
    machine = read_report(probes, timeout=60.0)
    lp = rep.loop
    t_send = match_sends(timing[:, 0], sends)
    tb = breakdown(timing, t_send, machine.stalls)
    dump = getattr(args, "offboard_dump", None)
    if dump:
        np.savez(dump, timing=timing, t_send=t_send, sends=sends,
                 stalls=np.asarray(machine.stalls, dtype=float).reshape(-1, 2))
    hover_err = next((r.value for s in rep.steps if s.type == "hover" for r in s.results), None)
    return {
        "mock": kind, "gains": gains, "hover_s": hover, "status": rep.status,
        "pinned": ({"mock_cpu": cpu_list[0], "ground_station_cpu": cpu_list[-1]} if pinned
                   else None),
        "realtime_priority": rt if rt and rt_ok else None,
        "loop_rate_hz": {"value": lp.get("rate_hz"), "target": 100.0},
        "jitter_p99_ms": {"value": tb.get("loop_jitter_p99_ms"), "target": "< 2"},
        "vehicle_pacing_jitter_p99_ms": {"value": tb.get("vehicle_pacing_jitter_p99_ms")},
        "host_added_jitter_p99_ms": {"value": tb.get("host_added_jitter_p99_ms")},
        "host_added_jitter_p99_ms_excluding_machine_stalls": {
            "value": tb.get("host_added_jitter_p99_ms_excluding_machine_stalls"), "target": "< 2"},
        "latency_p50_ms": {"value": tb.get("latency_p50_ms"), "target": "< 1"},
        "latency_p99_ms": {"value": tb.get("latency_p99_ms")},
        "latency_p99_ms_excluding_machine_stalls": {
            "value": tb.get("latency_p99_ms_excluding_machine_stalls"), "target": "< 1"},
        "compute_p99_ms": {"value": lp.get("compute_p99_ms")},
        "timing": tb,
        "machine_stalls": machine.summary(),
        "vehicle_log_jitter_p99_ms": {"value": lp.get("cf_jitter_p99_ms")},
        "missed_periods": lp.get("missed"), "steps": lp.get("steps"),
        "hover_max_error_m": {"value": hover_err, "target": "< 0.05"},
        "link": {k: rep.link.get(k) for k in ("rx_rate_hz", "tx_rate_hz", "latency_p95_ms")},
        "note": "loop steps are paced by the mock's 100 Hz log stream as received; host-added "
                "jitter = variation of (step time - vehicle send time); latency = sample complete "
                "on the cflib thread -> setpoint handed to cflib; 'excluding machine stalls' "
                "drops samples whose window overlaps a gap of a per-CPU sleep probe",
    }
