"""Thrust maps at PWM level from flight logs, beside the thesis' linear K_cmd (eq 3.17).

With motor PWM (x_i = PWM_i/65535) and the battery voltage V in the log, the specific force
f = acc.z·g [m/s²] is modelled per mass as

* ``linear``     f = k·Σx_i
* ``quadratic``  f = a·Σx_i + b·Σx_i²
* ``voltage``    f = (a + c·V)·Σx_i + (b + d·V)·Σx_i²

and fitted on levels: every feature goes through the actuator model A' and the filter H, the
specific force through H, per gap-free segment, no intercept. Unlike eq 3.17 there is no
derivative: a derivative removes the accelerometer bias but also every level information, and
a two-coefficient map fitted to slopes only reproduces the slope near the flown PWM, not the
thrust (on a synthetic log such a fit put the hover PWM at 55 600 for a vehicle hovering at
38 300). The price is the accelerometer's bias in the level (~1 %). The model is chosen by
5-fold cross-validation over 1 s blocks (mean squared residual of H·f); all are
reported side by side with the hover PWM they predict (all four motors equal, f = g) at the
log's mean voltage and the PWM the vehicle actually hovered at (median of the mean PWM).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cfindi.errors import EstimationError
from cfindi.fw import ident_names as FN
from cfindi.ident.motors import pwm_columns, vbat_series
from cfindi.ident.signals import GRAVITY, Prep, actuator_tau_for, segment_rows
from cfindi.ident.uncertainty import block_ids
from cfindi.logs import FlightLog, LogMeta
from cfindi.logs.segments import segment_log

MODELS = ("linear", "quadratic", "voltage")


def _features(model: str, sx: np.ndarray, sx2: np.ndarray, v: np.ndarray) -> np.ndarray:
    if model == "linear":
        return sx[:, None]
    if model == "quadratic":
        return np.column_stack([sx, sx2])
    return np.column_stack([sx, sx2, v * sx, v * sx2])


@dataclass
class PwmMapResult:
    """Per-mass coefficients per model, CV scores, the choice and hover PWMs."""

    coef: dict[str, list[float]]
    cv_mse: dict[str, float]
    chosen: str
    hover_pwm: dict[str, float]
    hover_pwm_measured: float
    vbat_mean: float
    n: int
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"estimator": "thrust-map (PWM level)",
                "criterion": "5-fold block cross-validation (MSE of H f, levels)",
                "chosen": self.chosen, "coef_per_mass": self.coef, "cv_mse": self.cv_mse,
                "hover_pwm": self.hover_pwm, "hover_pwm_measured": self.hover_pwm_measured,
                "vbat_mean_V": self.vbat_mean, "n": self.n, "warnings": self.warnings}


def _hover(model: str, c: list[float], v: float) -> float:
    if model == "linear":
        x = GRAVITY / (4 * c[0])
    else:
        a, b = (c[0], c[1]) if model == "quadratic" else (c[0] + c[2] * v, c[1] + c[3] * v)
        disc = a * a + 4 * b * GRAVITY / 4
        if disc < 0 or b == 0:
            return float("nan") if b != 0 else GRAVITY / (4 * a) * 65535.0
        x = (-a + math.sqrt(disc)) / (2 * b)
    return float(x * 65535.0) if 0 < x <= 1.0 else float("nan")


def estimate_pwm_maps(log: FlightLog, *, tau: float | None = None, cutoff_hz: float = 8.0,
                      rate_hz: float | None = None, t_span: tuple[float, float] | None = None,
                      trim_s: float = 0.5, acc_lpf_hz: float | None = None,
                      folds: int = 5) -> PwmMapResult:
    """Fit the three PWM-level models (module docstring). LogFormatError/EstimationError when
    the log has no PWM, battery or acc.z columns or too little data."""
    pc = pwm_columns(log)
    vb = vbat_series(log)
    if pc is None or vb is None or FN.ACC_BODY[2] not in log:
        raise EstimationError(f"{log.path or 'log'}: PWM-level thrust maps need motor PWM, a "
                              f"battery column and acc.z")
    t_all = log.time
    cols = {n: log[n] for n in pc}
    cols["derived.vbat"] = np.interp(t_all, vb[1], vb[2])
    cols[FN.ACC_BODY[2]] = log[FN.ACC_BODY[2]]
    aux = FlightLog(t_all, cols, LogMeta(rate_hz=log.meta.rate_hz), log.path, log.kind)
    seg = segment_log(aux, list(cols), rate_hz, t_span, min_s=2 * trim_s + 0.2)
    prep = Prep(seg.rate_hz, cutoff_hz)
    tau_u, _ = actuator_tau_for(log, tau, 0)
    ys, feats, ts, sids, vs, pm = [], {m: [] for m in MODELS}, [], [], [], []
    for si, t, X, keep in segment_rows(seg, trim_s):
        P = X[:, :4]
        flying = np.all(P > 0, axis=1)
        m = keep & flying
        if not m.any():
            continue
        x = P / 65535.0
        sx, sx2, v = x.sum(axis=1), (x * x).sum(axis=1), X[:, 4]
        f = X[:, 5] * GRAVITY

        def tr(u: np.ndarray) -> np.ndarray:
            ua = prep.A(u, tau_u)
            if acc_lpf_hz:
                ua = Prep(prep.rate_hz, acc_lpf_hz).H(ua)
            return prep.H(ua)

        ys.append(prep.H(f)[m])
        for name in MODELS:
            F = _features(name, sx, sx2, v)
            feats[name].append(np.column_stack([tr(F[:, j]) for j in range(F.shape[1])])[m])
        ts.append(t[m])
        sids.append(np.full(int(m.sum()), si))
        vs.append(v[m])
        pm.append(P[m].mean(axis=1))
    if not ys or sum(y.size for y in ys) < 3 * prep.rate_hz:
        raise EstimationError(f"{log.path or 'log'}: less than 3 s of flight for PWM maps")
    y = np.concatenate(ys)
    blocks = block_ids(np.concatenate(ts), np.concatenate(sids), 1.0)
    ub = np.unique(blocks)
    fold_of = {b: i % folds for i, b in enumerate(ub)}
    fold = np.array([fold_of[b] for b in blocks])
    coef, cv = {}, {}
    for name in MODELS:
        X = np.concatenate(feats[name])
        c, *_ = np.linalg.lstsq(X, y, rcond=None)
        coef[name] = [float(v) for v in c]
        err = np.empty_like(y)
        for k in range(folds):
            trn = fold != k
            ck, *_ = np.linalg.lstsq(X[trn], y[trn], rcond=None)
            err[~trn] = y[~trn] - X[~trn] @ ck
        cv[name] = float(np.mean(err ** 2))
    chosen = min(cv, key=cv.get)
    vmean = float(np.mean(np.concatenate(vs)))
    hover = {n: _hover(n, coef[n], vmean) for n in MODELS}
    meas = float(np.median(np.concatenate(pm)))
    warn = []
    if not np.isfinite(hover[chosen]):
        warn.append(f"the chosen {chosen} map has no hover PWM in 0..65535")
    return PwmMapResult(coef, cv, chosen, hover, meas, vmean, int(y.size), warn)
