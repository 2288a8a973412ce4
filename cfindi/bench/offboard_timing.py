"""Where the offboard loop's timing goes: vehicle pacing, host path, machine stalls.

The offboard loop runs one step per telemetry sample, so its period is the sample *arrival*
period. With the vehicle's send time ``s_i`` of each sample (the mock records it; on a real
Crazyflie it is the firmware's hard real-time log timer), the step time ``t_i`` splits exactly:

    t_i - t_{i-1} = (s_i - s_{i-1}) + (d_i - d_{i-1}),   d_i = t_i - s_i (UDP + cflib + decode)

* vehicle pacing jitter: ``|s_i - s_{i-1} - T|`` — the mock process' own scheduling here;
* host-added jitter: ``|d_i - d_{i-1}|`` — what the link and the ground station add to the loop
  period (the loop's jitter behind a vehicle that paces perfectly);
* latency: sample complete on the host -> setpoint handed to cflib.
Each host-side figure is also given without the samples whose host-path window overlaps a gap
of a machine-stall probe (:mod:`cfindi.bench.stalls`). All times are CLOCK_MONOTONIC [s].
"""
from __future__ import annotations

import numpy as np

from cfindi.bench.stalls import overlaps

TS_WRAP = 1 << 24  #: the log timestamp is 24 bits of ms


def match_sends(t_cf: np.ndarray, sends: np.ndarray) -> np.ndarray:
    """Vehicle send time [s] of each sample (NaN where unknown).

    Args:
        t_cf: Crazyflie time of each sample [s] (unwrapped log timestamp).
        sends: (m, 3) rows ``(block id, timestamp [ms], send time [s])`` of the vehicle's log
            packets; a frame is complete when its LAST block is sent (max over its blocks).
    """
    t_cf = np.asarray(t_cf, dtype=float)
    out = np.full(t_cf.shape, np.nan)
    sends = np.asarray(sends, dtype=float).reshape(-1, 3)
    if not len(sends) or not len(t_cf):
        return out
    last: dict[int, float] = {}
    for ts, ts_send in zip(sends[:, 1].astype(np.int64), sends[:, 2]):
        k = int(ts)
        last[k] = max(ts_send, last.get(k, -np.inf))
    keys = np.round(t_cf * 1000.0).astype(np.int64) % TS_WRAP
    for i, k in enumerate(keys):
        out[i] = last.get(int(k), np.nan)
    return out


def _p(a: np.ndarray, q: float) -> float | None:
    a = a[np.isfinite(a)]
    return round(float(np.percentile(a, q)), 4) if len(a) else None


def breakdown(timing: np.ndarray, t_send: np.ndarray, stalls: list[tuple[float, float]],
              period_s: float = 0.01) -> dict:
    """Timing figures [ms] of the offboard loop (see module docstring).

    Args:
        timing: (n, 4) rows ``(t_cf, t_sample, t_step, t_sent)`` from
            :meth:`cfindi.offboard.controller.FlightController.timing`.
        t_send: (n,) vehicle send time of each row's sample (:func:`match_sends`).
        stalls: machine-stall intervals of the probes (all CPUs).
        period_s: nominal loop period [s].
    """
    timing = np.asarray(timing, dtype=float).reshape(-1, 4)
    if len(timing) < 3:
        return {"steps": int(len(timing))}
    _, t_sample, t_step, t_sent = timing.T
    t_send = np.asarray(t_send, dtype=float)
    T = period_s * 1e3
    dt = np.diff(t_step) * 1e3
    raw = np.abs(dt - np.median(dt))
    # a period is machine-affected if it or the one before it overlaps a stall
    bad_p = overlaps(t_step[:-1], t_step[1:], stalls)
    bad_p[1:] |= bad_p[:-1].copy()
    ds = np.diff(t_send) * 1e3
    d = (t_step - t_send) * 1e3
    added = np.abs(np.diff(d))
    # a host path [s_i, t_i] overlapping a stall: the sample's delivery met a paused CPU
    hit = overlaps(t_send, t_step, stalls) | ~np.isfinite(t_send)
    bad_a = hit[1:] | hit[:-1]
    lat = (t_sent - t_sample) * 1e3
    bad_l = overlaps(t_sample, t_sent, stalls)
    return {
        "steps": int(len(timing)),
        "matched_vehicle_sends": int(np.isfinite(t_send).sum()),
        "loop_period_p50_ms": _p(dt, 50),
        "loop_jitter_p99_ms": _p(raw, 99),
        "loop_jitter_p99_ms_excluding_machine_stalls": _p(raw[~bad_p], 99),
        "periods_overlapping_machine_stalls": int(bad_p.sum()),
        "vehicle_pacing_jitter_p99_ms": _p(np.abs(ds - T), 99),
        "host_path_delay_p50_ms": _p(d, 50),
        "host_path_delay_p99_ms": _p(d, 99),
        "host_added_jitter_p99_ms": _p(added, 99),
        "host_added_jitter_p99_ms_excluding_machine_stalls": _p(added[~bad_a], 99),
        "host_added_jitter_max_ms_excluding_machine_stalls": _p(added[~bad_a], 100),
        "host_paths_overlapping_machine_stalls": int(hit.sum()),
        "latency_p50_ms": _p(lat, 50),
        "latency_p99_ms": _p(lat, 99),
        "latency_p99_ms_excluding_machine_stalls": _p(lat[~bad_l], 99),
        "latencies_overlapping_machine_stalls": int(bad_l.sum()),
    }
