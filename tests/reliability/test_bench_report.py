"""`cfindi bench all` report: every figure next to its target, same-run baseline ratios."""
from __future__ import annotations

from cfindi.bench.report import build_report


def _raw():
    return {"machine": {"cpu_count": 2}, "benchmarks": {
        "sim": {"realtime_factor_single": {"value": 250.0, "target": 100.0, "meets": True},
                "realtime_factor_single_logged": 125.0,
                "vehicle_steps_per_s": {"10000": {"plant_only": {"best": 2e6}, "closed_loop": 1e6,
                                                  "target": 3e6}}},
        "link": {"connect_cold_s": 0.05, "connect_cold_target_s": 0.5, "connect_cached_s": 0.03,
                 "connect_cached_target_s": 0.2, "echo_p50_ms": 0.05, "echo_p50_target_ms": 0.2,
                 "echo_p99_ms": 1.5, "echo_p99_target_ms": 1.0, "packets_per_s": 40000,
                 "packets_per_s_target": 10000, "log_samples_lost": 0, "log_samples_lost_target": 0,
                 "pacing_drift_pct": -0.5, "pacing_drift_target_pct": 1.0,
                 "mock_cpu_share_pct": 12.0, "mock_cpu_target_pct": 30.0},
        "offboard": {"loop_rate_hz": {"value": 99.0, "target": 100.0},
                     "jitter_p99_ms": {"value": 3.0, "target": "< 2"},
                     "vehicle_pacing_jitter_p99_ms": {"value": 2.0},
                     "host_added_jitter_p99_ms_excluding_machine_stalls": {"value": 1.2,
                                                                            "target": "< 2"}},
        "gui": {"error": "RuntimeError: no display"},
        "ident": {"limits_percent": {"tau_fit": 3.0, "G2": 20.0},
                  "vehicles": {"cf21": {"worst_abs_error_percent": {"tau_fit": 0.6, "G2": 25.0}}}},
    }}


def test_figures_carry_targets_verdicts_and_same_run_ratios():
    rep = build_report(_raw())
    rows = {(r["bench"], r["figure"]): r for r in rep["figures"]}
    rtf = rows[("sim", "real-time factor, 1 vehicle, no logging")]
    assert rtf["target"] == 100.0 and rtf["meets"] is True
    logged = rows[("sim", "real-time factor with full logging")]
    assert logged["ratio"] == 0.5 and logged["meets"] is None  # no target: ratio only
    vs = rows[("sim", "plant vehicle-steps/s at N=10000 (best)")]
    assert vs["meets"] is False and vs["target"] == 3e6
    assert rows[("link", "echo round trip p99 [ms]")]["meets"] is False
    assert rows[("link", "echo round trip p99 [ms]")]["ratio"] == 30.0
    assert rows[("link", "connect cached [s]")]["ratio"] == 0.03 / 0.05
    assert rows[("link", "sim-time drift vs wall clock [%]")]["meets"] is True  # |-0.5| < 1
    jit = rows[("offboard", "offboard loop jitter p99, raw [ms]")]
    assert jit["target"] == 2.0 and jit["meets"] is False and jit["ratio"] == 1.5
    host = rows[("offboard", "host_added_jitter_p99_ms_excluding_machine_stalls")]
    assert host["target"] == 2.0 and host["op"] == "<" and host["meets"] is True
    assert rows[("offboard", "loop_rate_hz")]["meets"] is False  # generic {"value","target"}
    assert rows[("ident", "cf21: tau_fit worst |error| [%]")]["meets"] is True
    assert rows[("ident", "cf21: G2 worst |error| [%]")]["meets"] is False
    assert rep["summary"]["benchmarks_failed"] == ["gui"]
    assert "link: echo round trip p99 [ms]" in rep["summary"]["missing_target"]
    assert rep["machine"] == {"cpu_count": 2}
