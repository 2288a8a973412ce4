"""Smoke test of `cfindi bench montecarlo` on a tiny case (structure and consistency only; speed
figures are never asserted in tests)."""
from __future__ import annotations

import json

from cfindi.cli.main import main


def test_bench_montecarlo_small_case(tmp_path, capsys):
    out = tmp_path / "mc.json"
    rc = main(["bench", "montecarlo", "--mc-n", "48", "--mc-duration", "0.4", "--mc-chunk", "16",
               "--mc-workers", "2", "--mc-smoke", "--out", str(out)])
    assert rc == 0
    rep = json.loads(out.read_text())
    assert "not meaningful" in rep["smoke"]  # a smoke report says its figures mean nothing
    assert rep["n"] == 48 and rep["vehicle_steps"] == 48 * 400
    for name in ("in_process_1_thread", "in_process_all_threads", "dask"):
        r = rep[name]
        assert r["identical_to_in_process"] is True  # same numbers on every executor
        assert r["wall_s"] > 0 and r["vehicle_steps_per_s"] > 0
        # the full case's estimate is this run's wall time scaled by the step count
        ratio = r["estimated_full_case_wall_s"] / r["wall_s"]
        assert abs(ratio - 1e10 / (48 * 400)) < 1e-6 * ratio
        assert r["peak_rss_mb_this_process"] > 0
        assert r["cpu_s"] > 0 and r["vehicle_steps_per_cpu_s"] > 0
    assert rep["dask"]["workers"] == 2 and len(rep["dask"]["worker_peak_rss_mb"]) == 2
    assert rep["scaling_efficiency"] > 0 and rep["cpu_efficiency"] > 0
    err = capsys.readouterr().err
    for name in ("in_process_1_thread", "dask"):  # progress per execution on stderr
        assert f"montecarlo {name}: 3/3 chunks" in err
