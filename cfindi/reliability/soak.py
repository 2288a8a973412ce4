"""Soak: a long mission on the mock (its own process) with memory / thread / sample accounting.

The ground station (:class:`~cfindi.mission.runner.MissionRunner`, this process) flies x steps of
0.2 m every ``hold`` seconds for ``duration_s`` while the mock drops ``loss_out`` of the datagrams
it sends (log data included). Every ``sample_s`` of wall time this process records its RSS, its
thread count and (``tracemalloc=True``) the traced Python heap. Growth is measured from the end of
a warm-up (``warmup_frac`` of the window) to the end. The flight recorder keeps one row per sample
in memory *by design* (for the pass/fail criteria); that part is reported separately
(``recorder_bytes``) and subtracted from the traced growth.

Log accounting: every telemetry sample the stream delivered must be in the flight log (rows), and
every sample missing from the log (gaps in the vehicle's 10 ms timestamps) must be explained by a
datagram the mock dropped on purpose (``lost_frames <= mock_dropped_out``).
"""
from __future__ import annotations

import threading
import time
import tracemalloc as tm
from pathlib import Path

import numpy as np

from cfindi.reliability.mockhost import MockHost
from cfindi.reliability.runtime import rss_kib


#: files whose allocations grow by design: the recorder's in-memory rows (np.r_ -> numpy)
DESIGN_FILES = ("cfindi/mission/recorder.py", "numpy/lib/_index_tricks_impl.py")
#: files holding bounded buffers (deques with maxlen, ring buffers) that fill up, then stop:
#: FlightController timing deques (20 000 entries), Vehicle rx/tx times (4 000), streamer (2 000)
BOUNDED_FILES = ("cfindi/offboard/controller.py", "cfindi/link/vehicle.py",
                 "cfindi/link/streamer.py", "cfindi/link/ring.py", "cfindi/link/telemetry.py")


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
    snaps: dict[str, tm.Snapshot] = {}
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
            warm_at = window["t0"] + warmup_frac * duration_s
            while not stop.is_set():
                now = time.monotonic()
                if tracemalloc and "warm" not in snaps and now >= warm_at:
                    snaps["warm"] = tm.take_snapshot()
                rows = len(runner.flight.recorder._rows) if runner.flight else 0
                samples.append({"t": now - window["t0"], "rss_kib": rss_kib(),
                                "threads": threading.active_count(), "rows": rows,
                                "traced": tm.get_traced_memory()[0] if tm.is_tracing() else -1})
                stop.wait(sample_s)
            if tracemalloc:
                snaps["end"] = tm.take_snapshot()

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
                 "reason": rep.reason, "window_s": window.get("t1", np.nan) - window.get("t0", np.nan),
                 "samples": len(samples), "loop": rep.loop}
    if len(warm) >= 2:
        a, b = warm[0], warm[-1]
        res.update(rss_start_kib=a["rss_kib"], rss_end_kib=b["rss_kib"],
                   rss_growth_kib=b["rss_kib"] - a["rss_kib"],
                   threads_min=min(s["threads"] for s in warm),
                   threads_max=max(s["threads"] for s in warm),
                   recorder_rows_added=b["rows"] - a["rows"])
    if "warm" in snaps and "end" in snaps:
        diff = snaps["end"].compare_to(snaps["warm"], "filename")
        total = sum(d.size_diff for d in diff)
        def part(suffixes: tuple[str, ...]) -> int:
            return sum(d.size_diff for d in diff if d.traceback[0].filename.endswith(suffixes))

        rec = part(DESIGN_FILES)
        bounded = part(BOUNDED_FILES)
        res.update(traced_growth_bytes=total, recorder_bytes=rec, bounded_buffers_bytes=bounded,
                   traced_growth_unexplained_bytes=total - rec - bounded,
                   top_growth=[(d.traceback[0].filename.split("/site-packages/")[-1][-60:],
                                d.size_diff) for d in diff[:5]])
        if res.get("recorder_rows_added"):
            res["recorder_bytes_per_row"] = rec / res["recorder_rows_added"]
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
