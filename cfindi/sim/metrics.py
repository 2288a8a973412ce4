"""Response metrics (pure functions on arrays) and the JSON summary of a run.

Definitions (literature-and-parameters.md 4.1):

* rise time: time from 10 % to 90 % of the step (first crossings) [s];
* settling time (2 %): time after the step until the response stays within 2 % of the step size
  around the final reference for the rest of the segment [s] (NaN if it never settles);
* overshoot: peak excursion beyond the new reference in the step direction, % of the step size;
* steady-state error: |mean(y) - y_ref| over the last ``tail`` seconds of the segment [units of y];
* RMS tracking error: sqrt(mean ||p - p_ref||^2) over the run [m];
* max tilt: largest angle between body z and world z [deg];
* disturbance recovery: time after a disturbance event until |a - a_ref| (50 ms centred moving
  average) stays below ``tol`` until the next event [s].
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from cfindi.errors import ConfigError


def _f(v: float) -> float | None:
    """JSON-friendly float (NaN -> None)."""
    v = float(v)
    return None if not math.isfinite(v) else v


def step_metrics(t: np.ndarray, y: np.ndarray, t_step: float, y0: float, y1: float,
                 t_end: float | None = None, band: float = 0.02, tail: float = 0.5) -> dict:
    """Metrics of the response ``y(t)`` to a reference step y0 -> y1 at ``t_step`` (until t_end)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise ConfigError("step_metrics needs 1-D t and y of equal length")
    step = y1 - y0
    if step == 0.0:
        raise ConfigError("step of zero size")
    t_end = t[-1] if t_end is None else t_end
    sel = (t >= t_step) & (t <= t_end)
    ts, ys = t[sel], y[sel]
    if ts.size < 2:
        raise ConfigError("step segment has fewer than two samples")
    frac = (ys - y0) / step  # normalised: 0 -> 1
    i10 = np.flatnonzero(frac >= 0.1)
    i90 = np.flatnonzero(frac >= 0.9)
    rise = ts[i90[0]] - ts[i10[0]] if i10.size and i90.size else float("nan")
    out_band = np.flatnonzero(np.abs(ys - y1) > band * abs(step))
    if out_band.size == 0:
        settle = 0.0
    elif out_band[-1] == ys.size - 1:
        settle = float("nan")
    else:
        settle = ts[out_band[-1] + 1] - t_step
    overshoot = max(0.0, float(np.max(frac) - 1.0)) * 100.0
    tail_sel = ts >= max(t_step, ts[-1] - tail)
    sse = abs(float(np.mean(ys[tail_sel])) - y1)
    return {"t_step": t_step, "from": y0, "to": y1, "rise_time_s": _f(rise),
            "settling_time_2pct_s": _f(settle), "overshoot_pct": overshoot,
            "steady_state_error": sse, "peak": float(ys[np.argmax(frac)])}


def find_steps(t: np.ndarray, ref: np.ndarray, min_size: float = 1e-6) -> list[tuple[float, float, float, float]]:
    """Steps of a piecewise-constant reference: list of (t_step, y0, y1, t_end)."""
    ref = np.asarray(ref, dtype=float)
    t = np.asarray(t, dtype=float)
    idx = np.flatnonzero(np.abs(np.diff(ref)) > min_size) + 1
    bounds = list(idx) + [len(t)]
    steps = []
    for a, b in zip(idx, bounds[1:]):
        steps.append((float(t[a]), float(ref[a - 1]), float(ref[a]), float(t[b - 1])))
    return steps


def rms(e: np.ndarray, axis: int | None = None) -> np.ndarray | float:
    """Root mean square of ``e`` (norm over the last axis if ``e`` is (..., k) vectors and axis=None)."""
    e = np.asarray(e, dtype=float)
    if e.ndim >= 2 and axis is None:
        return float(np.sqrt(np.mean(np.sum(e * e, axis=-1))))
    return np.sqrt(np.mean(e * e, axis=axis))


def moving_average(y: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over ``n`` samples (zero phase; edges use the available samples)."""
    y = np.asarray(y, dtype=float)
    if n <= 1:
        return y.copy()
    c = np.concatenate([[0.0], np.cumsum(y)])
    i = np.arange(y.size)
    lo = np.clip(i - n // 2, 0, y.size)
    hi = np.clip(i - n // 2 + n, 0, y.size)
    return (c[hi] - c[lo]) / (hi - lo)


def recovery_time(t: np.ndarray, err: np.ndarray, t_event: float, tol: float,
                  t_next: float | None = None, smooth_s: float = 0.0) -> float:
    """Time after ``t_event`` until |err| stays below ``tol`` until ``t_next`` (NaN if never).

    ``smooth_s`` > 0 first applies a centred moving average of that length [s] to ``err`` (so
    that sensor noise on a reference does not count as "not recovered").
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(err, dtype=float)
    if smooth_s > 0.0 and t.size > 1:
        e = moving_average(e, int(round(smooth_s / np.median(np.diff(t)))))
    e = np.abs(e)
    t_next = t[-1] if t_next is None else t_next - 0.5 * smooth_s  # window must not see the next event
    sel = (t >= t_event) & (t <= t_next)
    ts, es = t[sel], e[sel]
    if ts.size == 0:
        return float("nan")
    bad = np.flatnonzero(es > tol)
    if bad.size == 0:
        return 0.0
    if bad[-1] == es.size - 1:
        return float("nan")
    return float(ts[bad[-1] + 1] - t_event)


def run_summary(res) -> dict[str, Any]:
    """JSON-ready summary of a :class:`~cfindi.sim.result.SimResult` (single vehicle or batch).

    Fields: ``exit_status``, ``rms_tracking_error_m``, ``max_tilt_deg``, ``max_pos_error_m``,
    ``steps`` (per reference step of each axis: rise/settling/overshoot/steady-state error),
    ``realtime_factor``; for a batch every per-vehicle figure becomes a list.
    """
    if res.batch_shape:
        per = [run_summary(res.vehicle(i)) for i in np.ndindex(*res.batch_shape)]
        keys = ("rms_tracking_error_m", "max_tilt_deg", "max_pos_error_m")
        return {"exit_status": res.overall_status.name,
                "exit_status_per_vehicle": [p["exit_status"] for p in per],
                **{k: [p[k] for p in per] for k in keys},
                "steps": [p["steps"] for p in per], "realtime_factor": res.info.get("realtime_factor")}
    from cfindi.sim.status import ExitStatus

    out: dict[str, Any] = {"exit_status": ExitStatus(int(res.status)).name,
                           "status_time_s": _f(res.status_time)}
    if res.t.size == 0:
        return out
    e = res.pos - res.ref_pos
    finite = np.all(np.isfinite(e), axis=-1)
    out["rms_tracking_error_m"] = _f(rms(e[finite])) if finite.any() else None
    out["max_pos_error_m"] = _f(np.max(np.linalg.norm(e[finite], axis=-1))) if finite.any() else None
    out["max_tilt_deg"] = _f(np.degrees(np.nanmax(res.tilt)))
    steps = []
    for k, ax in enumerate("ned"):
        for (ts, y0, y1, te) in find_steps(res.t, res.ref[:, k]):
            m = step_metrics(res.t, res.pos[:, k], ts, y0, y1, te)
            m["axis"] = ax
            steps.append(m)
    out["steps"] = steps
    out["realtime_factor"] = res.info.get("realtime_factor")
    return out
