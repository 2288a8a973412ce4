"""Actuator time constant from step responses: nonlinear least squares of eq 3.11 and the 63.2 %
rule (thesis §3.3.2, Fig 3-7).

Steps are detected in a command column (default: the collective thrust command, flown as thrust
steps in attitude mode) and the response is a column proportional to the actuator state (default
``acc.z``: the specific force is thrust/mass; a logged rotor speed works the same way). For each
step at t_s with size Δu the response is fitted with

    a(t) = y0 + Δy·(1 − exp(−(t − t_s − t_d)/T))   for t ≥ t_s + t_d, y0 before      (eq 3.11)

(k = Δy/Δu free, t_d = ``delay_s`` or fitted with ``fit_delay``). The 63.2 % rule reads the time
the (5-sample centred average of the) response first crosses y0 + 0.632·(y_end − y0), y_end the
mean of the last 15 % of the hold (5-6 T after the step). Results: mean over steps with a
t-based 95 % interval, and the
firmware's ``act_dyn_*`` α = 1 − exp(−2 ms/T).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

from cfindi.control.filters import butterworth2_fw_coeffs, lowpass2_filter
from cfindi.errors import EstimationError
from cfindi.fw import ident_names as FN
from cfindi.ident.signals import (CMD_THRUST, FW_RATE_HZ, GRAVITY, alpha_from_tau,
                                  check_duration, check_finite, pick_one)
from cfindi.logs import FlightLog


@dataclass
class StepFit:
    """One detected step: start [s], command change, fitted T, 63.2 % T, fit RMS, curves."""

    t_step: float
    du: float
    dy: float
    tau_fit: float
    tau_63: float
    delay: float
    rms: float
    t: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    y_fit: np.ndarray = field(repr=False)


@dataclass
class ActuatorResult:
    """Time constant by fit and by the 63.2 % rule (mean over steps, 95 % intervals)."""

    tau_fit: float
    tau_fit_ci95: float
    tau_63: float
    tau_63_ci95: float
    steps: list[StepFit]
    command: str
    response: str
    drag_column: str | None = None
    rejected: int = 0                #: steps dropped as outliers (bad fit)

    @property
    def act_dyn(self) -> float:
        """Firmware α at 500 Hz from the fitted T."""
        return alpha_from_tau(self.tau_fit, FW_RATE_HZ)

    @property
    def act_dyn_ci95(self) -> float:
        """95 % half-width of α (delta method: dα/dT = −(1 − α)·Ts/T²)."""
        ts = 1.0 / FW_RATE_HZ
        return float((1.0 - self.act_dyn) * ts / self.tau_fit ** 2 * self.tau_fit_ci95)

    def fw_params(self) -> dict[str, float]:
        a = float(self.act_dyn)
        return {name: a for name in FN.ACT_DYN}

    def to_dict(self) -> dict:
        return {"estimator": "actuator", "method": "NLLS of eq 3.11 per step; 63.2 % rule",
                "command": self.command, "response": self.response,
                "drag_regressor": self.drag_column,
                "tau_fit_s": self.tau_fit, "tau_fit_ci95_s": self.tau_fit_ci95,
                "tau_63_s": self.tau_63, "tau_63_ci95_s": self.tau_63_ci95,
                "n_steps": len(self.steps), "n_rejected": self.rejected,
                "act_dyn_500Hz": self.act_dyn,
                "firmware": self.fw_params(),
                "steps": [{"t": s.t_step, "du": s.du, "tau_fit_s": s.tau_fit,
                           "tau_63_s": s.tau_63, "delay_s": s.delay, "rms": s.rms}
                          for s in self.steps]}


def _mean_ci(x: np.ndarray) -> tuple[float, float]:
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return float(x.mean()), float("inf")
    return float(x.mean()), float(stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / np.sqrt(x.size))


def detect_steps(t: np.ndarray, c: np.ndarray, min_step: float, hold_s: float,
                 pre_s: float, tol: float = 0.1) -> list[int]:
    """Indices k where c jumps by ≥ ``min_step`` and is flat (±tol·|jump|) ``pre_s`` before and
    ``hold_s`` after."""
    dt = float(np.median(np.diff(t)))
    npre, nhold = max(2, int(round(pre_s / dt))), max(4, int(round(hold_s / dt)))
    dc = np.diff(c)
    out = []
    for k in np.flatnonzero(np.abs(dc) >= min_step) + 1:
        if k - npre < 0 or k + nhold > c.size:
            continue
        jump = c[k] - c[k - 1]
        before, after = c[k - npre:k], c[k:k + nhold]
        if np.all(np.abs(before - c[k - 1]) <= tol * abs(jump)) and \
                np.all(np.abs(after - c[k]) <= tol * abs(jump)):
            if not out or k - out[-1] >= nhold:
                out.append(int(k))
    return out


def _model(p: np.ndarray, tt: np.ndarray, fit_delay: bool, delay: float,
           dv: np.ndarray | None = None) -> np.ndarray:
    tau, y0, dy = p[0], p[1], p[2]
    td = p[3] if fit_delay else delay
    s = np.clip(tt - td, 0.0, None)
    out = y0 + dy * (1.0 - np.exp(-s / tau))
    if dv is not None:
        out = out + p[-1] * dv
    return out


def fit_step(tt: np.ndarray, y: np.ndarray, *, delay: float = 0.0, fit_delay: bool = False,
             tau0: float = 0.06, dv: np.ndarray | None = None,
             lpf: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """NLLS fit of eq 3.11 to one step (``tt`` time since the step [s]); returns (params, rms).

    With ``dv`` (the vertical-velocity change since the step, same samples) a drag term β·dv is
    fitted too (last parameter): the accelerometer measures (thrust − drag)/m, and the body
    drag of eq 3.2 grows with the climb speed a thrust step produces. ``lpf`` ([b0, b1, b2, a1,
    a2], cfindi.control.filters layout) is a known sensor low-pass the model is passed through
    (e.g. the Crazyflie's 30 Hz accelerometer filter) before it is compared with ``y``.
    """
    pre = tt < 0

    def model(p: np.ndarray) -> np.ndarray:
        m = _model(p, tt, fit_delay, delay, dv)
        if lpf is None:
            return m
        return lowpass2_filter(lpf, m - m[0]) + m[0]

    y0 = float(y[pre].mean()) if pre.any() else float(y[0])
    dy = float(y[-max(3, y.size // 5):].mean() - y0)
    p0 = [tau0, y0, dy] + ([max(delay, 1e-3)] if fit_delay else []) + \
        ([0.0] if dv is not None else [])
    lo = [1e-3, -np.inf, -np.inf] + ([0.0] if fit_delay else []) + \
        ([-np.inf] if dv is not None else [])
    hi = [2.0, np.inf, np.inf] + ([0.1] if fit_delay else []) + ([np.inf] if dv is not None else [])
    sol = optimize.least_squares(lambda p: model(p) - y, p0, bounds=(lo, hi), x_scale="jac")
    rms = float(np.sqrt(np.mean(sol.fun ** 2)))
    return sol.x, rms


def tau_63(tt: np.ndarray, y: np.ndarray, delay: float = 0.0) -> float:
    """Time [s] from the step (+delay) to 63.2 % of the final value (see module docstring)."""
    ys = np.convolve(y, np.ones(5) / 5.0, mode="same")
    ys[:2], ys[-2:] = y[:2], y[-2:]
    pre = tt < 0
    y0 = float(y[pre].mean()) if pre.any() else float(y[0])
    y_end = float(y[int(0.85 * y.size):].mean())
    level = y0 + 0.632 * (y_end - y0)
    sgn = np.sign(y_end - y0)
    post = np.flatnonzero((tt >= 0) & (sgn * (ys - level) >= 0))
    if post.size == 0:
        return float("nan")
    k = post[0]
    if k == 0 or tt[k - 1] < 0:
        return float(tt[k] - delay)
    # linear interpolation between the samples around the crossing
    f = (level - ys[k - 1]) / (ys[k] - ys[k - 1])
    return float(tt[k - 1] + f * (tt[k] - tt[k - 1]) - delay)


def estimate_actuator(log: FlightLog, *, command: str | None = None,
                      response: str = FN.ACC_BODY[2],
                      rate_hz: float | None = None, min_step: float = 1000.0,
                      hold_s: float = 0.38, pre_s: float = 0.05, delay_s: float = 0.0,
                      fit_delay: bool = False, min_steps: int = 2,
                      t_span: tuple[float, float] | None = None,
                      drag_column: str | None = "auto",
                      allow_gaps: bool = True,
                      acc_lpf_hz: float | None = None) -> ActuatorResult:
    """Estimate the actuator time constant from the steps of ``command`` seen in ``response``.

    For an accelerometer response the climb-speed drag is fitted as well: ``drag_column`` is a
    vertical-velocity column, ``"auto"`` integrates the accelerometer itself (climb speed since
    the step; far less noisy than a velocity estimate), None = no drag term. The 63.2 % rule is
    then applied to the response with the fitted drag term removed. ``allow_gaps``: steps whose
    window touches a hole in the log are skipped (default; False refuses a log with holes).
    ``acc_lpf_hz``: the response passed a known 2nd-order Butterworth (real Crazyflie
    accelerometer: 30 Hz); the fit includes it and the 63.2 % rule subtracts its DC group delay
    √2/(2π·f_c). Without it a 30 Hz filter makes T ≈ 29 % too long.

    Raises LogFormatError for missing columns/NaNs and EstimationError when fewer than
    ``min_steps`` clean steps (≥ ``min_step`` command units, flat for ``hold_s``) are found.
    """
    from cfindi.ident.signals import ensure_commands

    log, _, _ = ensure_commands(log)
    cmd = command or pick_one(log, CMD_THRUST, "thrust command")
    log.require([cmd, response], purpose="actuator estimation")
    integrate = drag_column == "auto" and response in FN.ACC_BODY
    if drag_column == "auto":
        drag_column = None
    cols = [cmd, response] + ([drag_column] if drag_column else [])
    if allow_gaps:
        t, X, valid = log.uniform_masked(cols, rate_hz, t_span, max_gap=1.5, guard_s=0.0)
    else:
        t, X = log.uniform(cols, rate_hz, t_span)
        valid = np.ones(t.shape, dtype=bool)
    check_finite(X, cols, str(log.path or "log"))
    check_duration(t, hold_s + pre_s, "actuator estimation")
    c, y = X[:, 0], X[:, 1]
    dt0 = float(np.median(np.diff(t)))
    npre0, nhold0 = int(round(pre_s / dt0)), int(round(hold_s / dt0))
    ks = [k for k in detect_steps(t, c, min_step, hold_s, pre_s)
          if valid[max(0, k - npre0):k + nhold0].all()]
    if len(ks) < min_steps:
        raise EstimationError(
            f"{log.path or 'log'}: found {len(ks)} clean steps of ≥ {min_step:g} in {cmd} "
            f"(flat {pre_s:g} s before and {hold_s:g} s after); need {min_steps}. Fly thrust "
            f"steps (cfindi.ident.manoeuvres) or lower --min-step")
    dt = float(np.median(np.diff(t)))
    npre, nhold = int(round(pre_s / dt)), int(round(hold_s / dt))
    fits = []
    for k in ks:
        sl = slice(k - npre, k + nhold)
        tt = t[sl] - t[k]
        dv = None
        if drag_column:
            vz = X[sl, 2]
            dv = np.where(tt >= 0, vz - vz[npre], 0.0)
        elif integrate:   # climb speed since the step: ∫ (f − f_before) dt, f = acc·g
            yy = (y[sl] - y[sl][:npre].mean()) * GRAVITY
            dv = np.where(tt >= 0, np.concatenate([[0.0], np.cumsum(
                0.5 * (yy[1:] + yy[:-1]) * np.diff(tt))]), 0.0)
            dv = dv - dv[npre]
            dv[:npre] = 0.0
        lpf = butterworth2_fw_coeffs(acc_lpf_hz, dt) if acc_lpf_hz else None
        p, rms = fit_step(tt, y[sl], delay=delay_s, fit_delay=fit_delay, dv=dv, lpf=lpf)
        td = float(p[3]) if fit_delay else delay_s
        yc = y[sl] - (p[-1] * dv if dv is not None else 0.0)   # drag-corrected response
        fits.append(StepFit(float(t[k]), float(c[k] - c[k - 1]), float(p[2]), float(p[0]),
                            tau_63(tt, yc, td + (np.sqrt(2) / (2 * np.pi * acc_lpf_hz)
                                                 if acc_lpf_hz else 0.0)), td, rms, tt, yc,
                            _model(p, tt, fit_delay, delay_s, dv) -
                            (p[-1] * dv if dv is not None else 0.0)))
    # robustness: drop steps whose fit failed (floor contact, a collision, a saturated motor):
    # residual RMS above 3x the median, or T outside [0.5, 2] x the median T
    rms_med = float(np.median([f.rms for f in fits]))
    tau_med = float(np.median([f.tau_fit for f in fits]))
    good = [f for f in fits if f.rms <= 3.0 * rms_med and 0.5 * tau_med <= f.tau_fit <= 2 * tau_med]
    rejected = len(fits) - len(good)
    if len(good) < min_steps:
        raise EstimationError(f"{log.path or 'log'}: only {len(good)} of {len(fits)} steps fit "
                              f"the first-order model; need {min_steps}")
    fits = good
    tf, tfci = _mean_ci(np.array([f.tau_fit for f in fits]))
    t63 = np.array([f.tau_63 for f in fits])
    t63 = t63[np.isfinite(t63)]
    if t63.size == 0:
        raise EstimationError("63.2 % level never reached in any step")
    tm, tmci = _mean_ci(t63)
    return ActuatorResult(tf, tfci, tm, tmci, fits, cmd, response,
                          drag_column or ("integrated " + response if integrate else None),
                          rejected)
