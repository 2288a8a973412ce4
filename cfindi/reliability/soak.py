"""Soak: a long mission on the mock (its own process) with memory / thread / sample accounting.

The ground station (:class:`~cfindi.mission.runner.MissionRunner`, this process) flies x steps of
0.2 m every ``hold`` seconds for ``duration_s`` while the mock drops ``loss_out`` of the datagrams
it sends (log data included). Every ``sample_s`` of wall time this process records its RSS, its
thread count and (``tracemalloc=True``) the traced Python heap. Growth is measured from the end of
a warm-up (``warmup_frac`` of the window) to the end. The flight recorder keeps one row per sample
in memory *by design* (for the pass/fail criteria) and bounded deques fill during the first
~200 s; both are counted (rows, entries) and their size (``ROW_BYTES``, ``DEQUE_FLOAT_BYTES``)
subtracted from the traced growth; the rest is ``traced_growth_unexplained_bytes``.

Log accounting: every telemetry sample the stream delivered must be in the flight log (rows), and
every sample missing from the log (gaps in the vehicle's 10 ms timestamps) must be explained by a
datagram the mock dropped on purpose (``lost_frames <= mock_dropped_out``).
"""
from __future__ import annotations

import sys
import threading
import time
import tracemalloc as tm
from pathlib import Path

import numpy as np

from cfindi.reliability.mockhost import MockHost
from cfindi.reliability.runtime import rss_kib


#: memory of one recorder row: a float64 array of 12 (sys.getsizeof) + its list slot [B]
ROW_BYTES = sys.getsizeof(np.zeros(12)) + 8
#: one float in a bounded deque: the float object + its slot [B]
DEQUE_FLOAT_BYTES = sys.getsizeof(1.0) + 8


def _bounded_len(f) -> int:
    """Entries in the bounded (maxlen) deques that fill during the first ~200 s of a flight:
    FlightController steps, timing, compute (3 x 20 000), Vehicle rx/tx times (2 x 4 000), streamer (2 000)."""
    c, v = f.ctrl, f.vehicle
    n = len(c._t_steps) + len(c._timing) + len(c._comp) + len(v._rx_times) + len(v._tx_times)
    return n + (len(v.streamer._send_times) if v.streamer is not None else 0)


def _mission(duration_s: float, hold: float):
    from cfindi.mission.spec import mission_from_dict

    n = max(2, int(round(duration_s / hold)))
    targets = [[0.2 if k % 2 == 0 else 0.0, 0.0, -0.5] for k in range(n)]
    return mission_from_dict({"mission": {"name": "soak", "mode": "offboard"}, "steps": [
        {"type": "arm"}, {"type": "takeoff", "height": 0.5, "duration": 1.5, "hold": 1.0},
        {"type": "steps", "label": "soak", "targets": targets, "hold": hold},
        {"type": "land", "duration": 1.5}]}, source="reliability-soak")


def run_soak(duration_s: float, out_dir: str | Path, *, loss_out: float = 0.05, hold: float = 4.0,
             sample_s: float = 1.0, warmup_frac: float = 0.3, tracemalloc: bool = True,
             seed: int = 1) -> dict:
    from cfindi.logs import read_log
    from cfindi.mission.runner import MissionRunner

    out_dir = Path(out_dir)
    samples: list[dict] = []
    window: dict[str, float] = {}
    stop = threading.Event()
    with MockHost(seed=seed) as host:
        runner = MissionRunner(_mission(duration_s, hold), uri=host.uri, out_dir=out_dir)

        def progress(p) -> None:
            if p.kind == "start" and p.title == "soak":
                host.faults(loss_out=loss_out)
                window["t0"] = time.monotonic()
                threading.Thread(target=sampler, name="soak-sampler", daemon=True).start()
            elif p.kind == "start" and p.title.endswith("land"):
                window["t1"] = time.monotonic()
                stop.set()
                host.faults(loss_out=0.0)

        def sampler() -> None:
            # cheap O(1) probes only: a tracemalloc snapshot takes seconds with the GIL held
            # and would itself stall the link into a failsafe
            while not stop.is_set():
                f = runner.flight
                samples.append({"t": time.monotonic() - window["t0"], "rss_kib": rss_kib(),
                                "threads": threading.active_count(),
                                "rows": len(f.recorder._rows) if f else 0,
                                "bounded": _bounded_len(f) if f else 0,
                                "traced": tm.get_traced_memory()[0] if tm.is_tracing() else -1})
                stop.wait(sample_s)

        runner.progress.connect(progress)
        if tracemalloc:
            tm.start(1)
        try:
            rep = runner.run()
        finally:
            stop.set()
            if tracemalloc:
                tm.stop()
        stats = host.request("stats")
    warm = [s for s in samples if s["t"] >= warmup_frac * duration_s]
    res: dict = {"duration_s": duration_s, "loss_out": loss_out, "status": rep.status,
                 "reason": rep.reason, "failsafe_events": [list(e) for e in rep.failsafe_events],
                 "window_s": window.get("t1", np.nan) - window.get("t0", np.nan),
                 "samples": len(samples), "loop": rep.loop}
    if len(warm) >= 2:
        a, b = warm[0], warm[-1]
        rows = b["rows"] - a["rows"]
        bounded = b["bounded"] - a["bounded"]
        res.update(rss_start_kib=a["rss_kib"], rss_end_kib=b["rss_kib"],
                   rss_growth_kib=b["rss_kib"] - a["rss_kib"],
                   threads_min=min(s["threads"] for s in warm),
                   threads_max=max(s["threads"] for s in warm),
                   growth_window_s=b["t"] - a["t"], recorder_rows_added=rows,
                   bounded_entries_added=bounded)
        if tracemalloc:
            total = b["traced"] - a["traced"]
            res.update(traced_growth_bytes=total, recorder_bytes=rows * ROW_BYTES,
                       bounded_buffers_bytes=bounded * DEQUE_FLOAT_BYTES,
                       traced_growth_unexplained_bytes=total - rows * ROW_BYTES
                       - bounded * DEQUE_FLOAT_BYTES)
    log = read_log(out_dir / "soak_offboard.csv")
    t_cf = log.time
    dt = np.diff(t_cf)
    lost = int(np.sum(np.maximum(np.round(dt / 0.01) - 1, 0)))
    n_rows = len(log)
    res.update(log_rows=n_rows, log_complete=not log.truncated,
               recorder_rows=len(runner.flight.recorder._rows) if runner.flight else -1,
               log_lost_frames=lost, log_lost_frac=lost / max(1, n_rows + lost),
               expected_lost_frac=1 - (1 - loss_out) ** 2,
               mock_dropped_out=stats["dropped_out"], mock_handler_errors=len(stats["errors"]),
               mock_rss_kib=stats["rss_kib"], mock_threads=stats["threads"])
    return res
