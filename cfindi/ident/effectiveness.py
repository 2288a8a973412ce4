"""Control effectiveness G1 (roll, pitch, yaw) and G2 (yaw) by least squares, thesis eqs 3.9-3.10.

Per axis, with the firmware's scalar model ω̇ = g1·u_a + G2·u̇_a (u_a the actuator state of the
legacy mixer input, motor units), the same filter H on both sides and one more derivative to remove
biases (eq 3.10):

    ω̈_f = G1·u̇_fa + G2·ü_fa,    ω_f = H·ω,  u_fa = H·A'·u.

G1 [rad/s² per motor unit] is the same number in SI and firmware units (``ctrlINDI.g1_*``). G2 in
SI is [rad/s² per (motor unit/s)]; the firmware's ``ctrlINDI.g2`` multiplies the change of the
increment per 2 ms step, so g2 = G2 / Ts = G2·500. G2 is estimated for yaw only (the firmware
has no roll/pitch G2; rotor spin-up torques act about z).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cfindi.errors import EstimationError
from cfindi.fw import ident_names as FN
from cfindi.ident.ls import LsFit, ols_hac
from cfindi.ident.signals import (CMD_RPY, CMD_THRUST, FW_RATE_HZ, GYRO, Prep, actuator_tau_for,
                                  body_rates, check_duration, check_finite, pick)
from cfindi.logs import FlightLog

AXES = ("p", "q", "r")
AXIS_NAMES = ("roll", "pitch", "yaw")


@dataclass
class AxisEffectiveness:
    """Fit of one axis; ``g2``/``g2_ci95`` only for yaw (NaN otherwise)."""

    axis: str
    g1: float
    g1_ci95: float
    g2_si: float
    g2_si_ci95: float
    r2: float
    tau: float
    tau_source: str
    fit: LsFit = field(repr=False)
    t: np.ndarray = field(repr=False)
    regressors: np.ndarray = field(repr=False)   #: (n, k): u̇_fa, [ü_fa (yaw),] [others' u̇_fa]
    target: np.ndarray = field(repr=False)       #: ω̈_f
    coupling: dict[str, float] = field(default_factory=dict)  #: off-diagonal G1 (other axes)

    @property
    def g2_fw(self) -> float:
        """Firmware ``ctrlINDI.g2`` (per 2 ms step)."""
        return self.g2_si * FW_RATE_HZ

    @property
    def g2_fw_ci95(self) -> float:
        return self.g2_si_ci95 * FW_RATE_HZ


@dataclass
class EffectivenessResult:
    """G1/G2 of the three axes plus the settings used."""

    axes: list[AxisEffectiveness]
    rate_hz: float
    cutoff_hz: float
    columns: dict[str, list[str]]

    def axis(self, name: str) -> AxisEffectiveness:
        return next(a for a in self.axes if a.axis == name)

    def fw_params(self) -> dict[str, float]:
        """Firmware parameter values (keys are firmware names)."""
        out = {FN.G1[AXES.index(a.axis)]: float(a.g1) for a in self.axes}
        out[FN.G2] = float(self.axis("r").g2_fw)
        return out

    def to_dict(self) -> dict:
        """JSON-ready summary (SI and firmware units, 95 % intervals, R²)."""
        ax = {}
        for a in self.axes:
            d = {"G1": a.g1, "G1_ci95": a.g1_ci95, "unit_G1": "rad/s^2 per motor unit",
                 "r2": a.r2, "n": a.fit.n, "tau_actuator_model_s": a.tau,
                 "tau_source": a.tau_source}
            if a.axis == "r":
                d.update(G2=a.g2_si, G2_ci95=a.g2_si_ci95, unit_G2="rad/s^2 per (motor unit/s)")
            if a.coupling:
                d["G1_offdiagonal"] = {AXIS_NAMES[AXES.index(k)]: v for k, v in a.coupling.items()}
            ax[AXIS_NAMES[AXES.index(a.axis)]] = d
        fw = self.fw_params()
        ci = {FN.G1[AXES.index(a.axis)]: a.g1_ci95 for a in self.axes}
        ci[FN.G2] = self.axis("r").g2_fw_ci95
        return {"estimator": "effectiveness", "method": "OLS on eq 3.10, Newey-West 95 % CI",
                "rate_hz": self.rate_hz, "filter_cutoff_hz": self.cutoff_hz,
                "columns": self.columns, "si": ax,
                "firmware": {k: {"value": v, "ci95": ci[k]} for k, v in fw.items()}}


def estimate_effectiveness(log: FlightLog, *, tau: float | None = None, cutoff_hz: float = 8.0,
                           rate_hz: float | None = None, t_span: tuple[float, float] | None = None,
                           trim_s: float = 0.5, min_duration_s: float = 3.0,
                           thrust_min: float = 1000.0, min_cmd_std: float = 20.0,
                           max_rel_ci: float = 0.5, coupled: bool = True,
                           allow_gaps: bool = False,
                           gyro_lpf_hz: float | None = None) -> EffectivenessResult:
    """Estimate G1 (all axes) and G2 (yaw) from a flight log (eq 3.10).

    ``tau`` [s] is the actuator model time constant (default: the log's ``ctrlINDI.act_dyn_*``).
    Rows with a thrust command below ``thrust_min`` are ignored (on the ground), as are
    ``trim_s`` seconds at both ends (filter start-up). Raises LogFormatError for missing columns
    or NaNs and EstimationError if an axis is not excited (command std < ``min_cmd_std`` motor
    units, or a 95 % interval wider than ``max_rel_ci`` of the estimate).

    ``coupled`` (default): each axis is regressed on the commands of all three axes, so the
    off-diagonal terms of the full G1 (inertia products, asymmetries) are estimated alongside
    instead of biasing the diagonal when the commands are correlated (closed loop); the
    firmware uses only the diagonal. ``coupled=False`` is the per-axis eq 3.10 as printed.
    ``allow_gaps``: holes in the log (radio packet loss) are masked out with 0.5 s margins
    instead of being an error. ``gyro_lpf_hz``: the rates passed a known 2nd-order Butterworth
    (real Crazyflie: 80 Hz); the commands get the same filter so both sides stay synchronised
    (without it the 80 Hz gyro filter makes yaw G2 ≈ 15 % low).
    """
    rate_cols = pick(log, GYRO, "body-rate")
    cmd_cols = pick(log, CMD_RPY, "roll/pitch/yaw command")
    thr = log.first_present(*CMD_THRUST)
    cols = list(rate_cols) + list(cmd_cols) + ([thr] if thr else [])
    if allow_gaps:
        t, X, valid = log.uniform_masked(cols, rate_hz, t_span)
    else:
        t, X = log.uniform(cols, rate_hz, t_span)
        valid = np.ones(t.shape, dtype=bool)
    where = f"{log.path or 'log'}"
    check_finite(X, cols, where)
    check_duration(t, min_duration_s + 2 * trim_s, "effectiveness estimation")
    prep = Prep(rate_hz=float(rate_hz or log.rate_hz), cutoff_hz=cutoff_hz)
    omega = body_rates(rate_cols, X[:, 0:3])
    u = X[:, 3:6]
    mask = (t >= t[0] + trim_s) & (t <= t[-1] - trim_s) & valid
    if thr:
        mask &= X[:, 6] >= thrust_min
    if mask.sum() < min_duration_s * prep.rate_hz:
        raise EstimationError(f"{where}: only {mask.sum() / prep.rate_hz:.2f} s in flight "
                              f"(thrust >= {thrust_min}); need {min_duration_s:.1f} s")
    w_dd = prep.D(prep.D(prep.H(omega)))
    lags = int(np.ceil(2.0 * prep.rate_hz / cutoff_hz))
    uds, taus = [], []
    for i in range(3):
        sd = float(np.std(u[mask, i]))
        if sd < min_cmd_std:
            raise EstimationError(f"{where}: no excitation on the {AXIS_NAMES[i]} axis "
                                  f"({cmd_cols[i]} std {sd:.1f} < {min_cmd_std} motor units); "
                                  f"fly doublets or chirps (cfindi.ident.manoeuvres)")
        taus.append(actuator_tau_for(log, tau, i))
        ua = prep.A(u[:, i], taus[i][0])
        if gyro_lpf_hz:
            ua = Prep(prep.rate_hz, gyro_lpf_hz).H(ua)
        uds.append(prep.D(prep.H(ua)))
    axes = []
    for i, ax in enumerate(AXES):
        tau_i, src = taus[i]
        ud = uds[i]
        others = [j for j in range(3) if j != i] if coupled else []
        # column order kept stable for users of `regressors`/`fit.theta`: own u̇_fa, then ü_fa
        # (yaw G2), then the other axes' u̇_fa (coupling)
        g2col = [prep.D(ud)] if ax == "r" else []
        regs = [ud] + g2col + [uds[j] for j in others]
        R = np.column_stack(regs)[mask]
        y = w_dd[mask, i]
        fit = ols_hac(R, y, lags)
        if not np.isfinite(fit.rel_ci95[0]) or fit.rel_ci95[0] > max_rel_ci or fit.theta[0] <= 0:
            raise EstimationError(
                f"{where}: {AXIS_NAMES[i]} effectiveness not identifiable from this log "
                f"(G1 = {fit.theta[0]:.3g} ± {fit.ci95[0]:.2g}); more excitation is needed")
        g2, g2ci = (fit.theta[1], fit.ci95[1]) if ax == "r" else (float("nan"), float("nan"))
        off = 1 + len(g2col)
        coupling = {AXES[j]: float(fit.theta[off + k]) for k, j in enumerate(others)}
        axes.append(AxisEffectiveness(ax, float(fit.theta[0]), float(fit.ci95[0]), float(g2),
                                      float(g2ci), fit.r2, tau_i, src, fit, t[mask], R, y,
                                      coupling))
    return EffectivenessResult(axes, prep.rate_hz, cutoff_hz,
                               {"rates": list(rate_cols), "commands": list(cmd_cols),
                                "thrust": [thr] if thr else []})
