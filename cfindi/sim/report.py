"""Scenario summaries (JSON) and output files (CSV log, flight log, PNG figures).

Summary fields (all SI; angles in degrees where the key says ``_deg``):

* ``exit_status``: COMPLETE | DIVERGED | CRASHED | NAN (worst vehicle for a batch);
* ``rms_tracking_error_m``: sqrt(mean ||p - p_ref||^2); ``max_pos_error_m``; ``max_tilt_deg``;
* ``steps``: one entry per reference step and axis: ``rise_time_s`` (10-90 %),
  ``settling_time_2pct_s``, ``overshoot_pct``, ``steady_state_error`` [m], ``peak`` [m];
* ``disturbance`` (disturbance scenario): ``acc_recovery_attach_s`` / ``acc_recovery_remove_s``
  (time until the 50 ms moving average of a_z - a_z,ref stays below 10 % of the disturbance
  acceleration m_r g / m; a_z is the true kinematic acceleration, a_z,ref the controller's),
  ``max_altitude_deviation_m``, ``peak_acc_error_mps2``;
* ``gyro`` (gyro scenario): the no-gyro run's summary and the maximum differences;
* ``montecarlo``: per-metric ``mean/std/min/p5/p50/p95/max`` over the vehicles and status counts;
* ``realtime_factor``: simulated time / wall time of the run.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from cfindi.params.vehicle import VehicleParams
from cfindi.sim import figures
from cfindi.sim.export import write_flight_log
from cfindi.sim.metrics import recovery_time, run_summary
from cfindi.sim.result import ExitStatus
from cfindi.sim.scenarios import ScenarioRun


def _spread(v: np.ndarray) -> dict[str, float | None]:
    v = np.asarray([np.nan if x is None else x for x in v], dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"n": 0}
    q = np.percentile(v, [5, 50, 95])
    return {"n": int(v.size), "mean": float(v.mean()), "std": float(v.std()), "min": float(v.min()),
            "p5": float(q[0]), "p50": float(q[1]), "p95": float(q[2]), "max": float(v.max())}


def disturbance_metrics(run: ScenarioRun) -> dict[str, Any]:
    """Acceleration recovery after attaching / removing the mass (see module docstring)."""
    res, f = run.result, run.facts
    aref = figures.controller_signal(res, "acc_ref_z")
    out: dict[str, Any] = {}
    tol = 0.1 * f["disturbance_acc_mps2"]
    if aref is not None:
        err = res.acc[:, 2] - np.asarray(aref)
        out["acc_recovery_attach_s"] = recovery_time(res.t, err, f["t_attach_s"], tol,
                                                     f["t_remove_s"], smooth_s=0.05)
        out["acc_recovery_remove_s"] = recovery_time(res.t, err, f["t_remove_s"], tol, smooth_s=0.05)
        out["peak_acc_error_mps2"] = float(np.max(np.abs(err[res.t >= f["t_attach_s"]])))
        out["tolerance_mps2"] = tol
    out["max_altitude_deviation_m"] = float(np.max(np.abs(res.pos[:, 2] - res.ref[:, 2])))
    return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in out.items()}


def scenario_summary(run: ScenarioRun) -> dict[str, Any]:
    """The JSON summary of a scenario run."""
    s: dict[str, Any] = {"scenario": run.name, **{k: v for k, v in run.facts.items()
                                                  if not isinstance(v, list) or run.name != "montecarlo"}}
    if run.name == "montecarlo":
        rs = run_summary(run.result)
        counts = {e.name: int(np.sum(run.result.status == e)) for e in ExitStatus}
        step = [st[0] if st else {} for st in rs["steps"]]
        s["exit_status"] = rs["exit_status"]
        s["montecarlo"] = {
            "status_counts": counts,
            "rms_tracking_error_m": _spread(rs["rms_tracking_error_m"]),
            "max_tilt_deg": _spread(rs["max_tilt_deg"]),
            **{k: _spread([d.get(k) for d in step]) for k in
               ("rise_time_s", "settling_time_2pct_s", "overshoot_pct", "steady_state_error")},
            "factors": {k: _spread(run.facts[k]) for k in ("mass_factor", "inertia_factor",
                                                          "thrust_factor")}}
        s["realtime_factor"] = run.result.info.get("realtime_factor")
        return s
    s.update(run_summary(run.result))
    if run.name == "disturbance":
        s["disturbance"] = disturbance_metrics(run)
    if run.name == "gyro":
        off = run_summary(run.extra["no_gyro"])
        s["gyro"] = {"without_gyro": off,
                     "max_position_difference_m": run.facts["max_position_difference_m"],
                     "max_pitch_difference_deg": run.facts["max_pitch_difference_deg"]}
    return s


def write_outputs(run: ScenarioRun, vehicle: VehicleParams, out_dir: str | Path,
                  make_figures: bool = True) -> dict[str, Any]:
    """Write CSV log(s), the flight log, the JSON summary and the figures; return the summary."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = run.name
    summary = scenario_summary(run)
    files: list[str] = []
    res = run.result
    if res.batch_shape:
        files.append(str(res.to_npz(out / f"{name}.npz")))
        files.append(str(res.vehicle(0).to_csv(out / f"{name}_vehicle0.csv")))
    else:
        files.append(str(res.to_csv(out / f"{name}.csv")))
        files.append(str(write_flight_log(res, vehicle, out / f"{name}_flightlog.csv", name)))
        for key, extra in run.extra.items():
            files.append(str(extra.to_csv(out / f"{name}_{key}.csv")))
    if make_figures:
        if name in ("steps", "hover"):
            files.append(str(figures.fig_outer(res, out / f"{name}_outer_fig3-2.png")))
            files.append(str(figures.fig_inner(res, out / f"{name}_inner_fig3-3.png")))
        elif name == "gyro":
            files.append(str(figures.fig_gyro(res, run.extra["no_gyro"], out / "gyro_fig3-4.png")))
        elif name == "disturbance":
            files.append(str(figures.fig_disturbance(res, out / "disturbance_fig4-2.png")))
        elif name == "montecarlo":
            files.append(str(figures.fig_montecarlo(res, out / "montecarlo.png")))
    summary["files"] = files
    path = out / f"{name}_summary.json"
    path.write_text(json.dumps(summary, indent=2, default=float) + "\n", encoding="utf-8")
    summary["files"].append(str(path))
    return summary
