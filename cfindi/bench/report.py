"""One report for `cfindi bench all --json`: every benchmark's figures next to their targets.

:func:`build_report` takes the raw ``{"machine": ..., "benchmarks": {name: dict}}`` of
``cfindi bench all`` and adds ``figures``: one row per figure with its value, its target (with the
document that states it), whether it meets it, and, where the same run measured a baseline, the ratio
value / baseline. Rows come from the table :data:`FIGURES` plus any ``{"value", "target"}`` node
a benchmark returns; nothing is recomputed, so the raw per-benchmark dicts stay the reference.
"""
from __future__ import annotations

import math
import re
from typing import Any

Path = tuple[str, ...]

#: bench -> (figure, path to value, target (number or path), op, baseline path or None, source)
FIGURES: dict[str, list[tuple[str, Path, Any, str, Path | None, str]]] = {
    "sim": [
        ("real-time factor, 1 vehicle, no logging", ("realtime_factor_single", "value"),
         ("realtime_factor_single", "target"), ">=", None, "docs/core-plant-sim.md"),
        ("real-time factor with full logging", ("realtime_factor_single_logged",), None, "",
         ("realtime_factor_single", "value"), "baseline: no logging"),
        ("plant vehicle-steps/s at N=10000 (best)", ("vehicle_steps_per_s", "10000", "plant_only", "best"),
         ("vehicle_steps_per_s", "10000", "target"), ">=", None, "docs/core-plant-sim.md"),
        ("closed-loop vehicle-steps/s at N=10000", ("vehicle_steps_per_s", "10000", "closed_loop"),
         None, "", ("vehicle_steps_per_s", "10000", "plant_only", "best"), "baseline: plant only"),
    ],
    "link": [
        ("connect cold [s]", ("connect_cold_s",), ("connect_cold_target_s",), "<", None, "docs/mock.md"),
        ("connect cached [s]", ("connect_cached_s",), ("connect_cached_target_s",), "<",
         ("connect_cold_s",), "docs/mock.md; baseline: cold connect"),
        ("echo round trip p50 [ms]", ("echo_p50_ms",), ("echo_p50_target_ms",), "<", None, "docs/mock.md"),
        ("echo round trip p99 [ms]", ("echo_p99_ms",), ("echo_p99_target_ms",), "<",
         ("echo_p50_ms",), "docs/mock.md; baseline: p50"),
        ("echo packets/s", ("packets_per_s",), ("packets_per_s_target",), ">=", None, "docs/mock.md"),
        ("log samples lost (16 blocks x 100 Hz)", ("log_samples_lost",),
         ("log_samples_lost_target",), "<=", None, "docs/mock.md"),
        ("sim-time drift vs wall clock [%]", ("pacing_drift_pct",), ("pacing_drift_target_pct",),
         "|<|", None, "docs/mock.md"),
        ("mock loop CPU share [% of a core]", ("mock_cpu_share_pct",), ("mock_cpu_target_pct",),
         "<", None, "docs/mock.md"),
    ],
    "gui": [
        ("painted fps, slowest plot (12 curves x 100 Hz)", ("fps_painted_min_plot",),
         ("target_fps",), ">=", None, "docs/gui.md"),
        ("UI thread blocked, max [ms] (machine stalls excluded)",
         ("ui_block_max_ms_excluding_machine_stalls",), ("target_ui_block_max_ms",), "<",
         ("ui_block_max_ms_idle_baseline",), "docs/gui.md; baseline: idle window, same run"),
        ("UI heartbeat gap, max [ms] (raw)", ("ui_block_max_ms",), None, "",
         ("ui_block_max_ms_idle_baseline",), "baseline: idle window, same run"),
    ],
    "offboard": [
        ("offboard loop jitter p99, raw [ms]", ("jitter_p99_ms", "value"), ("jitter_p99_ms", "target"),
         "", ("vehicle_pacing_jitter_p99_ms", "value"),
         "docs/link-missions.md; baseline: the vehicle's (mock process') own log send pacing, same run"),
    ],
}
_OPS = {"<": lambda v, t: v < t, "<=": lambda v, t: v <= t, ">=": lambda v, t: v >= t,
        ">": lambda v, t: v > t, "|<|": lambda v, t: abs(v) < t}


def _get(d: Any, path: Path | None) -> Any:
    if path is None:
        return None
    for k in path:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def _num(x: Any) -> float | None:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return None
    return float(x)


def _target(spec: Any, bench: dict, op: str) -> tuple[float | None, str]:
    """A target given as a number, a path, or a string like "< 2" / ">= 100"."""
    t = _get(bench, spec) if isinstance(spec, tuple) else spec
    if isinstance(t, str):
        m = re.match(r"\s*(<=|>=|<|>)?\s*([-+0-9.eE]+)", t)
        if m:
            return float(m.group(2)), (op or m.group(1) or "<=")
        return None, op
    return _num(t), op


def _row(name: str, fig: str, value: Any, target: float | None, op: str, baseline: Any,
         source: str) -> dict:
    v = _num(value)
    row: dict = {"bench": name, "figure": fig, "value": v, "target": target,
                 "op": op or None, "source": source}
    row["meets"] = (None if v is None or target is None or not op or not math.isfinite(v)
                    else bool(_OPS[op](v, target)))
    b = _num(baseline)
    if b is not None and v is not None and abs(b) > 1e-9 * max(1.0, abs(v)):  # no ~0 baselines
        row["baseline"] = b
        row["ratio"] = v / b
    return row


def _generic(name: str, d: Any, prefix: str = "") -> list[dict]:
    """Every ``{"value": x, "target": t}`` node of a benchmark's dict."""
    rows = []
    if isinstance(d, dict):
        if "value" in d and "target" in d and _num(d.get("value")) is not None:
            t, op = _target(d["target"], {}, "")
            if op == "" and t is not None:
                op = ">="
            rows.append(_row(name, prefix.rstrip("."), d["value"], t, op, None, "benchmark"))
        else:
            for k, v in d.items():
                rows.extend(_generic(name, v, f"{prefix}{k}."))
    return rows


def _ident(bench: dict) -> list[dict]:
    """bench ident: worst |error| of every estimate per vehicle vs its limit (docs/identification.md)."""
    rows = []
    limits = bench.get("limits_percent", {})
    for veh, res in (bench.get("vehicles") or {}).items():
        worst = res.get("worst_abs_error_percent", {}) if isinstance(res, dict) else {}
        for k, lim in limits.items():
            if k in worst:
                rows.append(_row("ident", f"{veh}: {k} worst |error| [%]", worst[k], _num(lim),
                                 "<", None, "docs/identification.md"))
    return rows


def build_report(raw: dict) -> dict:
    """Add ``figures`` (value, target, meets, same-run ratio) and a ``summary`` to ``raw``."""
    rows: list[dict] = []
    for name, bench in raw.get("benchmarks", {}).items():
        if not isinstance(bench, dict) or "error" in bench:
            rows.append({"bench": name, "figure": "(benchmark did not run)",
                         "error": (bench or {}).get("error") if isinstance(bench, dict) else str(bench)})
            continue
        known = set()
        for fig, vpath, tspec, op, bpath, src in FIGURES.get(name, []):
            t, op2 = _target(tspec, bench, op) if tspec is not None else (None, op)
            rows.append(_row(name, fig, _get(bench, vpath), t, op2, _get(bench, bpath), src))
            known.add(".".join(vpath[:-1]) if vpath[-1] == "value" else ".".join(vpath))
        if name == "ident":
            rows.extend(_ident(bench))
        rows.extend(r for r in _generic(name, bench) if r["figure"] not in known)
    judged = [r for r in rows if r.get("meets") is not None]
    out = dict(raw)
    out["figures"] = rows
    out["summary"] = {"figures": len(rows), "with_target": len(judged),
                      "meeting_target": sum(1 for r in judged if r["meets"]),
                      "missing_target": [f"{r['bench']}: {r['figure']}" for r in judged if not r["meets"]],
                      "benchmarks_failed": [r["bench"] for r in rows if "error" in r],
                      "note": "2 vCPUs shared with other work: timings are noisy"}
    return out
