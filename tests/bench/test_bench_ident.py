"""Smoke test of the real-shaped timing part of `cfindi bench ident` (structure and sanity
only; speed is measured by the documented bench run, never asserted here)."""
from __future__ import annotations

from cfindi.bench.ident import BUDGET_S, real_shaped_timing


def test_real_shaped_timing_includes_every_estimator_and_the_rpm_method():
    r = real_shaped_timing(duration=8.0, probe_s=1.0)
    est = r["estimators"]
    assert any("--method rpm" in k and "tau redrawn" in k for k in est), est
    assert any("actuator" in k for k in est) and any("thrust-map" in k for k in est)
    assert r["rows"] > 3900 and r["budget_s"] == BUDGET_S
    for k, v in est.items():
        assert 0 < v["wall_s_without_pauses"] <= v["wall_s"], (k, v)   # pauses only left out
        assert v["cpu_s"] > 0, (k, v)
        assert v["within_budget"] == (v["wall_s_without_pauses"] <= BUDGET_S)
