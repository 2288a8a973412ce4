"""Before/after comparison of two validation flights (mission reports) and the disturbance
recovery measured vs predicted by the closed loop of the parameters (cfindi.analysis)."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

#: a criterion counts as changed only beyond this relative change AND this absolute one
#: (flight-to-flight scatter on the mock, measured with the same vehicle and parameters: hover
#: max error 0.040 and 0.051 m in two heavy-preset baselines; overshoot 1.2 % and 3.7 % of the
#: step in two tuned runs)
REL_TOL = 0.10
ABS_TOL = {"max_error": 0.012, "settle": 0.005, "settles": 0.005, "overshoot": 0.05,
           "max_deviation": 0.005, "ang.": 0.0}  # ang.: no floor, 10 % + the scatter
#: the inner-loop criterion's name prefix (one per axis: roll p, pitch q, yaw r)
TRACK = "inner: ang. accel. tracking rms"
#: the inner-loop criterion judged by the verdict (:func:`model_following_figures`)
FOLLOW = "inner: model-following rms"
TS_INDI = 0.002   #: [s] the firmware INDI's period (500 Hz)


def tracking_figures(log_path: str) -> dict[str, float]:
    """The inner loop's criterion, from a validation flight's log: per axis the rms [rad/s²]
    of ν − Ω̇_f (the INDI's angular-acceleration reference minus its filtered measured angular
    acceleration, ``ctrlINDI.ang_accel_ref_*`` / ``rate_d[*]``) from the first step after the
    take-off to the landing. What G1, G2 and T set: with them right, Ω̇_f follows ν (within the
    actuator and filter lag); the position criteria see it only through the outer loop. Empty
    when the log lacks the variables (a log from an older mission file)."""
    from cfindi.logs import read_log

    out: dict[str, float] = {}
    for axis, t, a, b, sel in _axes(read_log(log_path), finite_only=False) or ():
        out[f"{TRACK} {axis}"] = float(np.sqrt(np.mean((a[sel] - b[sel]) ** 2)))
    return out


def _axes(log, finite_only: bool):
    """Per axis ("p", "q", "r"): (axis, t, ν, Ω̇_f, in-window mask) of a validation log, from the
    first step after the take-off to the landing; None when the window or a variable is missing
    or a window has fewer than 20 samples (``finite_only``: NaN samples dropped first)."""
    from cfindi.fw import ident_names as FN

    t0, t1 = _window(log)
    if t0 is None or t1 is None:
        return None
    rows = []
    for axis, nu, wd in zip("pqr", FN.NU, FN.RATE_D):
        try:
            t, a = log.series(nu)
            tb, b = log.series(wd)
        except (KeyError, ValueError):
            return None
        k = min(len(t), len(tb))
        t, a, b = t[:k], a[:k], b[:k]
        if finite_only:
            ok = np.isfinite(a) & np.isfinite(b)
            t, a, b = t[ok], a[ok], b[ok]
        sel = (t >= t0) & (t < t1)
        if sel.sum() < 20:
            return None
        rows.append((axis, t, a, b, sel))
    return rows


def _window(log):
    ev = [e for e in log.events() if e.get("kind") == "step"]
    t0 = next((e["t"] for e in ev if "takeoff" not in e["title"] and "arm" not in e["title"]),
              None)
    return t0, next((e["t"] for e in ev if "land" in e["title"]), None)


def model_reference(t: np.ndarray, nu: np.ndarray, alpha: float, cutoff_hz: float) -> np.ndarray:
    """What the INDI's own model says Ω̇_f should be for the logged ν [rad/s²] at the log's
    instants ``t`` [s]: H(z)·A(z)·ν at 500 Hz (A = α/(z + α − 1) the actuator model of
    ``act_dyn``, H the firmware's 2nd-order Butterworth of ``filt_cutoff`` [Hz]); ν linearly
    interpolated onto the 500 Hz grid. With G1, G2 and T right the firmware's inversion cancels
    (firmware-indi.md 1.2: (g1 + g2(1 − z⁻¹))(u_c − u_f) = ν − Ω̇_f with Ω̇_f = (G1 + G2'(1 − z⁻¹))u_f
    gives Ω̇ = A·ν), so Ω̇_f − H·A·ν is what the parameters' errors leave (docs/tune.md)."""
    from scipy.signal import lfilter

    from cfindi.control.filters import butterworth2_fw_coeffs

    tf = np.arange(t[0], t[-1] + 1e-9, TS_INDI)
    x = np.interp(tf, t, nu)
    c = butterworth2_fw_coeffs(cutoff_hz, TS_INDI)
    ref = lfilter(c[:3], [1.0, c[3], c[4]], lfilter([0.0, alpha], [1.0, alpha - 1.0], x))
    return np.interp(t, tf, ref)


def model_following_figures(log_path: str, alpha: dict[str, float],
                            cutoff_hz: dict[str, float]) -> dict[str, float]:
    """The inner loop's judged criterion: per axis the rms [rad/s²] of Ω̇_f − H·A·ν
    (:func:`model_reference`, with the flight's own onboard ``alpha`` and ``cutoff_hz`` per
    axis "p", "q", "r") from the first step after the take-off to the landing. Smallest at the
    plant's true G1, G2 and T; ν − Ω̇_f is not (it drops with a too small g2, g1 or α: the
    loop gets faster than its model; docs/tune.md "What the firmware's g2 is"). Empty when the
    log lacks the variables."""
    from cfindi.logs import read_log

    out: dict[str, float] = {}
    for axis, t, a, b, sel in _axes(read_log(log_path), finite_only=True) or ():
        ref = model_reference(t, a, alpha[axis], cutoff_hz[axis])
        out[f"{FOLLOW} {axis}"] = float(np.sqrt(np.mean((b[sel] - ref[sel]) ** 2)))
    return out


def _figures(rep: dict) -> dict[str, float]:
    out = {}
    for s in rep.get("steps", []):
        for c in s.get("criteria", []):
            v = c.get("value")
            if v is not None and math.isfinite(float(v)):
                out[f"{s['title']}: {c['criterion']}"] = float(v)
    return out


def compare(before: dict, after: dict) -> list[dict[str, Any]]:
    """Rows (criterion, before, after, change better | worse | same); smaller is better."""
    b, a = _figures(before), _figures(after)
    rows = []
    for k in b:
        if k not in a:
            continue
        kind = k.rsplit(": ", 1)[-1].split()[0]
        tol = max(REL_TOL * abs(b[k]), ABS_TOL.get(kind, 0.005))
        d = a[k] - b[k]
        change = "better" if d < -tol else ("worse" if d > tol else "same")
        rows.append({"criterion": k, "before": b[k], "after": a[k], "change": change})
    return rows


def compare_runs(before: list[dict], after: list[dict], extra_before: list[dict] | None = None,
                 extra_after: list[dict] | None = None) -> list[dict[str, Any]]:
    """Rows over several validation flights before and after (mission reports): per criterion
    the means, their sample standard deviations and counts. The rule: a criterion changed
    (better / worse; smaller is better) when the difference of the means exceeds BOTH the
    single-flight minimum of :func:`compare` (10 % and ``ABS_TOL``) AND the 95 % half-width of
    the difference of means, t(0.975, Welch df)·sqrt(s_b²/n_b + s_a²/n_a) — the flights'
    own scatter. With one flight on a side its spread is unknown: only the minimum applies
    (the single-flight rule). ``extra_*``: per flight more figures (name -> value, e.g.
    :func:`tracking_figures`), judged by the same rule."""
    from scipy import stats

    fb = [{**_figures(r), **x} for r, x in zip(before, extra_before or [{}] * len(before))]
    fa = [{**_figures(r), **x} for r, x in zip(after, extra_after or [{}] * len(after))]
    rows = []
    for k in fb[0] if fb else ():
        b = np.array([f[k] for f in fb if k in f])
        a = np.array([f[k] for f in fa if k in f])
        if a.size == 0:
            continue
        kind = k.rsplit(": ", 1)[-1].split()[0]
        mb, ma = float(b.mean()), float(a.mean())
        tol = max(REL_TOL * abs(mb), ABS_TOL.get(kind, 0.005))
        sb = float(b.std(ddof=1)) if b.size > 1 else math.nan
        sa = float(a.std(ddof=1)) if a.size > 1 else math.nan
        half = 0.0
        if b.size > 1 and a.size > 1:
            vb, va = sb ** 2 / b.size, sa ** 2 / a.size
            se = math.sqrt(vb + va)
            if se > 0:
                df = (vb + va) ** 2 / (vb ** 2 / (b.size - 1) + va ** 2 / (a.size - 1))
                half = float(stats.t.ppf(0.975, df)) * se
        d = ma - mb
        thr = max(tol, half)
        change = "better" if d < -thr else ("worse" if d > thr else "same")
        rows.append({"criterion": k, "before": mb, "after": ma, "change": change,
                     "before_sd": sb, "after_sd": sa, "n_before": int(b.size),
                     "n_after": int(a.size), "threshold": thr, "ci95_diff": half})
    return rows


def disturbance_figures(log_path: str, est: dict, mass: float, *, tuned: bool) -> dict[str, Any]:
    """Recovery time [s] and peak after the 5 g mass steps, measured and predicted (the
    prediction uses the identified T and the nominal ``mass`` [kg]; ``tuned``: with the new
    parameters onboard)."""
    try:
        from cfindi.analysis.disturbance import analyze_disturbance
        from cfindi.logs import read_log

        from cfindi.ident.thrust_map import K_THR_FIRMWARE

        tau, kc = est.get("tau", {}), est.get("K_cmd", {})
        t = tau.get("value") if tau.get("status") == "ok" else None
        # K0 = identified / modelled thrust map (the onboard outer loop uses the firmware K_thr)
        k0 = kc["value"] / K_THR_FIRMWARE if kc.get("status") == "ok" else None
        res = analyze_disturbance(read_log(log_path), tau=t, vehicle_mass=mass, K0=k0)
        return {"events": [{"kind": e.kind, "recovery_s": e.recovery_s,
                            "recovery_pred_s": e.recovery_pred_s, "peak": e.peak,
                            "nrmse": e.nrmse} for e in res.events], "tuned": tuned}
    except Exception as exc:  # noqa: BLE001 - reported, not fatal (no disturbance off the mock)
        return {"error": f"{type(exc).__name__}: {exc}", "tuned": tuned}
