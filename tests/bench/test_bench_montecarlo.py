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


def test_bench_montecarlo_chosen_executions_shorter_baseline_and_json_per_execution(
        tmp_path, capsys):
    # only the chosen executions run, in the given order; the one-thread baseline runs the first
    # 16 of the 40 vehicles and is compared with the same vehicles of the first execution; each
    # execution's JSON and a per-chunk progress JSON are written as the run goes
    out, jd = tmp_path / "mc.json", tmp_path / "runs"
    rc = main(["bench", "montecarlo", "--mc-n", "40", "--mc-duration", "0.3", "--mc-chunk", "8",
               "--mc-runs", "all_threads,one_thread", "--mc-baseline-n", "16", "--mc-smoke",
               "--mc-json-dir", str(jd), "--out", str(out)])
    assert rc == 0
    rep = json.loads(out.read_text())
    assert rep["executions"] == ["in_process_all_threads", "in_process_1_thread"]
    assert "dask" not in rep and rep["scaling_efficiency"] is None
    one, allt = rep["in_process_1_thread"], rep["in_process_all_threads"]
    assert one["n"] == 16 and one["vehicle_steps"] == 16 * 300 and allt["n"] == 40
    assert one["compared_with"] == "in_process_all_threads" and one["vehicles_compared"] == 16
    assert one["identical_to_in_process"] is True
    assert "first 16 of the 40" in rep["baseline_note"]
    for name, r in (("in_process_1_thread", one), ("in_process_all_threads", allt)):
        saved = json.loads((jd / f"montecarlo_{name}.json").read_text())
        assert saved["vehicle_steps_per_cpu_s"] == r["vehicle_steps_per_cpu_s"]
        prog = json.loads((jd / f"montecarlo_{name}.progress.json").read_text())
        assert prog["chunks_done"] == prog["chunks"] == (2 if name == "in_process_1_thread" else 5)
        assert prog["vehicles_done"] == r["n"] and prog["cpu_s"] > 0
    err = capsys.readouterr().err
    assert "montecarlo in_process_1_thread: 2/2 chunks" in err
    assert "montecarlo dask" not in err


def test_bench_montecarlo_refuses_unknown_executions(tmp_path):
    for bad in (["--mc-runs", "dask,gpu"], ["--mc-runs", "dask,dask"],
                ["--mc-n", "10", "--mc-baseline-n", "11"]):
        assert main(["bench", "montecarlo", "--mc-smoke", *bad, "--out",
                     str(tmp_path / "x.json")]) == 2
        assert not (tmp_path / "x.json").exists()
