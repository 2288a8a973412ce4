"""`cfindi bench swarm` pieces that do not need a flight: start grid, per-vehicle verdict."""
from __future__ import annotations

import itertools
import math

import numpy as np

from cfindi.bench.swarm import _vehicle, grid_ned


def test_grid_keeps_vehicles_apart_and_inside_the_default_fence():
    for n in (1, 2, 5, 8, 16):
        g = grid_ned(n)
        assert len(g) == n
        assert all(abs(x) <= 1.0 and abs(y) <= 1.0 and z == 0.0 for x, y, z in g)
        assert all(math.dist(a, b) >= 0.6 - 1e-9 for a, b in itertools.combinations(g, 2))


def _timing(n: int, host_delay_ms, lat_ms: float):
    """Rows (t_cf, t_sample, t_step, t_sent) of a vehicle sending every 10 ms exactly."""
    s = 100.0 + 0.01 * np.arange(n)
    d = np.asarray(host_delay_ms, float) * 1e-3
    t_step = s + d
    rows = np.c_[s - 100.0, t_step, t_step, t_step + lat_ms * 1e-3]
    sends = np.c_[np.zeros(n), np.round((s - 100.0) * 1000.0), s]
    return rows.tolist(), sends.tolist()


def test_vehicle_verdict_uses_host_added_jitter_latency_and_rate():
    rows, sends = _timing(500, np.full(500, 0.5), 0.2)
    ok = _vehicle({"timing": rows, "loop": {"rate_hz": 100.0}, "status": "completed"}, sends, [])
    assert ok["pass_raw"] and ok["host_added_jitter_p99_ms"] < 0.01
    delay = np.full(500, 0.5)
    delay[::20] = 4.0  # every 20th sample 3.5 ms late: p99 of the jitter is 3.5 ms
    rows, sends = _timing(500, delay, 0.2)
    bad = _vehicle({"timing": rows, "loop": {"rate_hz": 100.0}, "status": "completed"}, sends, [])
    assert not bad["pass_raw"] and bad["host_added_jitter_p99_ms"] > 2.0
    # the same late samples inside machine stalls are left out of the corrected figure
    stalls = [(100.0 + 0.01 * k - 0.001, 100.0 + 0.01 * k + 0.005) for k in range(0, 500, 20)]
    fixed = _vehicle({"timing": rows, "loop": {"rate_hz": 100.0}, "status": "completed"},
                     sends, stalls)
    assert fixed["pass_excluding_machine_stalls"] and not fixed["pass_raw"]
    rows, sends = _timing(500, np.full(500, 0.5), 1.5)
    slow = _vehicle({"timing": rows, "loop": {"rate_hz": 100.0}, "status": "completed"}, sends, [])
    assert not slow["pass_raw"] and slow["latency_p99_ms"] > 1.0


def test_largest_n_needs_every_smaller_size_to_pass_and_skips_are_failures():
    from cfindi.bench.swarm import largest_passing, summary

    runs = [{"n": 1, "mode": "threads", "pass_raw": True},
            {"n": 2, "mode": "threads", "pass_raw": True},
            {"n": 4, "mode": "threads", "pass_raw": False},
            {"n": 8, "mode": "threads", "pass_raw": True},  # a lucky run after a failure
            {"n": 1, "mode": "processes", "pass_raw": False},
            {"n": 2, "mode": "processes", "pass_raw": True},
            {"n": 4, "mode": "processes", "skipped": "time budget"}]
    assert largest_passing(runs, "threads", "pass_raw") == 2
    assert largest_passing(runs, "processes", "pass_raw") == 0
    assert largest_passing(runs, "threads", "pass_excluding_machine_stalls") == 0
    s = summary(runs)
    assert s["processes"]["4"] == {"error": "time budget"}
    assert s["threads"]["2"]["pass_raw"] is True


def test_the_bench_is_bounded_by_its_time_budget(capsys):
    """A budget too small for any run: every run is skipped at once, with the numbers."""
    import argparse
    import time

    from cfindi.bench.swarm import run, run_estimate_s

    t0 = time.monotonic()
    out = run(argparse.Namespace(swarm_n="1,8", swarm_modes="threads,processes",
                                 swarm_hover=5.0, swarm_mocks_per_process=4,
                                 swarm_budget_s=run_estimate_s(1, 5.0) - 1.0))
    assert time.monotonic() - t0 < 5.0
    assert [r["n"] for r in out["runs"]] == [1, 1, 8, 8]
    assert all("time budget" in r["skipped"] for r in out["runs"])
    assert out["largest_n"] == {m: {"pass_raw": 0, "pass_excluding_machine_stalls": 0}
                                for m in ("threads", "processes")}
