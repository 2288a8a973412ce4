"""Smoke test of `cfindi bench sim` (structure and sanity only; numbers are never asserted as
speed targets in tests)."""
from __future__ import annotations

import json

from cfindi.cli.main import main


def test_bench_sim_quick_smoke(tmp_path, capsys):
    out = tmp_path / "b.json"
    rc = main(["bench", "sim", "--sim-smoke", "--sim-sizes", "8,40", "--sim-big", "24", "--json",
               "--out", str(out)])
    assert rc == 0
    rep = json.loads(out.read_text())
    assert "not meaningful" in rep["smoke"]  # a smoke report says its figures mean nothing
    assert rep["realtime_factor_single"]["target"] == 100.0
    assert rep["realtime_factor_single"]["value"] > 0
    vs = rep["vehicle_steps_per_s"]
    assert set(vs) == {"8", "40"} and vs["40"]["plant_only"]["best"] > 0
    assert "plant_only_parallel_kernel" in vs["40"]
    # RK4 at 1 kHz against the 64 kHz reference: the same trajectory to far below a millimetre
    assert rep["accuracy"]["max_position_error_m"] < 1e-6
    assert rep["accuracy"]["replay_matches_closed_loop_m"] == 0.0
    assert json.loads(capsys.readouterr().out)["vehicle"] == "cf21"
    fl = rep["fused_vs_loop"]
    for key in ("single_logged_realtime_factor", "closed_loop_vehicle_steps_per_s_24"):
        for engine in ("fused", "loop"):
            fig = fl[key][engine]
            assert fig["runs"] >= 2 and 0 < fig["median"] <= fig["best"]
            assert fig["stall_corrected_median"] >= fig["median"]  # pauses only ever left out
    assert fl["single_logged_realtime_factor"]["target"] == 1000.0
    prof = rep["profile_single"]  # where a single-vehicle run's time goes (issue 16 profile)
    us = prof["cpu_us_per_tick"]
    assert us["logged"] > 0 and us["no_log"] > 0
    assert 0.0 <= prof["python_overhead_fraction"] < 1.0
    split = prof["whole_call_split_s"]
    assert split["setup_s"] + split["loop_s"] + split["result_s"] <= split["whole_s"]
