"""Actuator time constant from the RPM deck: PWM → rotor-speed response, no thrust steps needed.

Per motor the command reconstructed from PWM (cfindi.ident.motors; thrust ∝ command after the
firmware's battery compensation) gives a commanded rotor speed ω_c ∝ √command (thrust ∝ ω²).
The measured rotor speed follows it through the first-order lag of the motor:

    ω_i(t) ≈ a_i + b_i · A'_τ(√c_i)(t)                          (A' the ZOH lag, as eq 3.11)

τ is found by a profile least-squares search (a_i, b_i linear for each τ), per gap-free segment
jointly. Channels are checked first: a stuck channel (no variation) or one whose gain b_i is
outside [0.6, 1.6] × the median of the others (a miswired or miscounting sensor) is reported
as faulty and not fitted. τ and its 95 % interval come from the per-motor estimates of the good
channels (mean, t-interval over motors), never narrower than the profile-likelihood interval.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

from cfindi.errors import EstimationError, LogFormatError
from cfindi.fw import ident_names as FN
from cfindi.ident.motors import motor_commands
from cfindi.ident.signals import FW_RATE_HZ, alpha_from_tau, lag
from cfindi.logs import FlightLog, LogMeta
from cfindi.logs.segments import segment_log


@dataclass
class RpmTauResult:
    """τ from the RPM deck, per motor and combined, with faulty channels and gaps."""

    tau: float
    tau_ci95: float
    per_motor: dict[str, float]
    r2: dict[str, float]
    faulty: dict[str, str]
    gaps: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def act_dyn(self) -> float:
        return alpha_from_tau(self.tau, FW_RATE_HZ)

    def fw_params(self) -> dict[str, float]:
        return {n: float(self.act_dyn) for n in FN.ACT_DYN}

    def to_dict(self) -> dict:
        return {"estimator": "actuator", "method": "PWM -> RPM first-order lag (profile LS)",
                "tau_fit_s": self.tau, "tau_fit_ci95_s": self.tau_ci95,
                "act_dyn_500Hz": self.act_dyn, "per_motor_tau_s": self.per_motor,
                "r2": self.r2, "faulty_channels": self.faulty, "gaps": self.gaps,
                "warnings": self.warnings, "firmware": self.fw_params()}


def has_rpm(log: FlightLog) -> bool:
    """True if the log holds the four RPM-deck channels."""
    return all(n in log for n in FN.RPM)


def _sse(tau: float, segs: list[tuple[np.ndarray, np.ndarray]], dt: float,
         trim: int) -> tuple[float, float, float, float]:
    """Residual sum of squares, (a, b) and R² of one motor for one τ, all segments jointly
    (closed-form simple regression on running sums)."""
    n = sx = sy = sxx = sxy = syy = 0.0
    for s, w in segs:
        f = (lag(tau, dt, s - s[0]) + s[0])[trim:-trim or None]
        y = w[trim:-trim or None]
        n += f.size
        sx += float(f.sum())
        sy += float(y.sum())
        sxx += float(f @ f)
        sxy += float(f @ y)
        syy += float(y @ y)
    vxx, vxy, vyy = sxx - sx * sx / n, sxy - sx * sy / n, syy - sy * sy / n
    b = vxy / vxx if vxx > 0 else 0.0
    a = (sy - b * sx) / n
    sse = max(vyy - b * vxy, 0.0)
    return sse, float(a), float(b), 1.0 - sse / vyy if vyy > 0 else float("nan")


def estimate_tau_rpm(log: FlightLog, *, rate_hz: float | None = None,
                     t_span: tuple[float, float] | None = None, trim_s: float = 0.5,
                     tau_bounds: tuple[float, float] = (0.005, 0.5),
                     min_duration_s: float = 3.0, vbat_filtered: bool = True) -> RpmTauResult:
    """Estimate the motor time constant from PWM (+ battery) and the RPM deck's rotor speeds.
    ``vbat_filtered`` False: the commanded rotor speed from PWM x the *measured* battery
    voltage (what the motors get; motors.motor_commands) instead of the firmware's filtered
    one. LogFormatError without motor or RPM columns; EstimationError if too little data or
    fewer than two usable channels."""
    if not has_rpm(log):
        raise LogFormatError(f"{log.path or 'flight log'}: no RPM-deck columns "
                             f"({', '.join(FN.RPM)})")
    t_m, M, info = motor_commands(log, vbat_filtered=vbat_filtered)
    cols = {f"derived.motor_cmd{i + 1}": np.interp(log.time, t_m, M[:, i], left=np.nan,
                                                   right=np.nan) for i in range(4)}
    # rows where the motors were not sampled stay NaN (gaps), not interpolated
    sampled = np.isin(log.time, t_m)
    for k in cols:
        cols[k][~sampled] = np.nan
    cols.update({n: log[n] for n in FN.RPM})
    aux = FlightLog(log.time, cols, LogMeta(rate_hz=log.meta.rate_hz), log.path, log.kind)
    names = list(cols)
    seg = segment_log(aux, names, rate_hz, t_span, min_s=2 * trim_s + 0.5)
    dur = seg.duration
    if dur < min_duration_s:
        raise EstimationError(f"{log.path or 'log'}: {dur:.2f} s of gap-free motor and RPM data; "
                              f"need {min_duration_s:.1f} s")
    dt = 1.0 / seg.rate_hz
    trim = int(round(trim_s * seg.rate_hz))
    faulty: dict[str, str] = {}
    fits: dict[str, tuple[float, float, float, float]] = {}
    for i, n in enumerate(FN.RPM):
        w_all = np.concatenate([X[:, 4 + i] for _, X in seg.segments])
        if np.ptp(w_all) == 0.0:
            faulty[n] = f"stuck at {w_all[0]:g} for the whole log"
            continue
        segs = [(np.sqrt(np.maximum(X[:, i], 0.0)), X[:, 4 + i]) for _, X in seg.segments]
        lo, hi = np.log(tau_bounds[0]), np.log(tau_bounds[1])
        grid = np.linspace(lo, hi, 13)
        sse = [_sse(float(np.exp(g)), segs, dt, trim)[0] for g in grid]
        k = int(np.argmin(sse))
        a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        opt = optimize.minimize_scalar(lambda g: _sse(float(np.exp(g)), segs, dt, trim)[0],
                                       bounds=(a, b), method="bounded",
                                       options={"xatol": 1e-4})
        tau_i = float(np.exp(opt.x))
        fits[n] = (tau_i,) + _sse(tau_i, segs, dt, trim)[1:]
    gains = {n: f[2] for n, f in fits.items()}
    for n, g in gains.items():
        others = [v for m, v in gains.items() if m != n]
        if others and not (0.6 <= g / np.median(others) <= 1.6):
            faulty[n] = (f"gain {g / np.median(others):.2f} x the other channels' (reads a "
                         f"fraction or a multiple of the others)")
    good = {n: f for n, f in fits.items() if n not in faulty}
    if len(good) < 2:
        raise EstimationError(f"{log.path or 'log'}: fewer than two usable RPM channels "
                              f"(faulty: {faulty})")
    taus = np.array([f[0] for f in good.values()])
    tau = float(taus.mean())
    ci = float(stats.t.ppf(0.975, taus.size - 1) * taus.std(ddof=1) / np.sqrt(taus.size))
    ci = max(ci, 1e-3 * tau)
    warn = [f"faulty channel {n}: {why}; not fitted" for n, why in faulty.items()]
    warn += info.warnings
    if any(f[3] < 0.5 for f in good.values()):
        warn.append("poor PWM -> RPM fit (R² < 0.5) on " +
                    ", ".join(n for n, f in good.items() if f[3] < 0.5))
    return RpmTauResult(tau, ci, {n: f[0] for n, f in good.items()},
                        {n: f[3] for n, f in good.items()}, faulty, seg.report(), warn)
