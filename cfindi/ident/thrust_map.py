"""Thrust mapping T/m = K_cmd·T_cmd by least squares, thesis eqs 3.13-3.17 (Fig 3-8).

Eq 3.17 differentiates the vertical acceleration and the actuator-filtered command:
v̈ = K_cmd·Ṫ_cmd,a. We use the accelerometer's specific force along body z, f = acc.z·g, which
*is* the thrust per mass (no gravity, no attitude projection, so roll/pitch motion does not
matter); ``stateEstimate.az`` (world, gravity removed, + up) is the fallback and is valid only
near level flight. Both sides get the same filter H and one derivative (bias removal):

    d/dt H·f = K_cmd · d/dt H·A'·T_cmd.

K_cmd is in (m/s²) per motor unit, the unit of the firmware's compile-time ``K_thr`` = 2.473e-4.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cfindi.errors import EstimationError
from cfindi.fw import ident_names as FN
from cfindi.fw import names as _fwn
from cfindi.ident.ls import LsFit, ols_hac
from cfindi.ident.signals import (CMD_THRUST, GRAVITY, Prep, actuator_tau_for, check_duration,
                                  check_finite, pick_one)
from cfindi.logs import FlightLog

#: Firmware K_thr (position_controller_indi.c, via cfindi.fw.names), (m/s^2) per thrust-command
#: unit; a compile-time constant, not a parameter.
K_THR_FIRMWARE = float(_fwn.K_THR)
ACC_CANDIDATES = (FN.ACC_BODY[2], FN.STATE_AZ)


@dataclass
class ThrustMapResult:
    """K_cmd with 95 % interval and R²; comparison with the firmware's K_thr."""

    k_cmd: float
    k_cmd_ci95: float
    r2: float
    tau: float
    tau_source: str
    command: str
    response: str
    fit: LsFit = field(repr=False)
    t: np.ndarray = field(repr=False)
    acc_f: np.ndarray = field(repr=False)      #: H·f [m/s^2]
    cmd_fa: np.ndarray = field(repr=False)     #: H·A'·T_cmd [motor units]

    @property
    def hover_command(self) -> float:
        """Thrust command that balances gravity, g/K_cmd [motor units]."""
        return GRAVITY / self.k_cmd

    def to_dict(self) -> dict:
        return {"estimator": "thrust-map", "method": "OLS on eq 3.17 (specific force)",
                "K_cmd": self.k_cmd, "K_cmd_ci95": self.k_cmd_ci95,
                "unit": "m/s^2 per motor unit", "r2": self.r2,
                "K_thr_firmware": K_THR_FIRMWARE,
                "ratio_to_firmware": self.k_cmd / K_THR_FIRMWARE,
                "hover_command": self.hover_command, "command": self.command,
                "response": self.response, "tau_actuator_model_s": self.tau,
                "tau_source": self.tau_source}


def estimate_thrust_map(log: FlightLog, *, tau: float | None = None, cutoff_hz: float = 8.0,
                        rate_hz: float | None = None, t_span: tuple[float, float] | None = None,
                        trim_s: float = 0.5, min_duration_s: float = 3.0,
                        thrust_min: float = 1000.0, min_cmd_std: float = 100.0,
                        max_rel_ci: float = 0.2, allow_gaps: bool = False,
                        acc_lpf_hz: float | None = None) -> ThrustMapResult:
    """Estimate K_cmd from the thrust command and the measured specific force (eq 3.17).

    ``allow_gaps``: holes in the log are masked out (0.5 s margins) instead of an error.
    ``acc_lpf_hz``: the accelerometer's own low-pass (real Crazyflie: 30 Hz), applied to the
    command side too (K ≈ 1.5 % low without it)."""
    cmd = pick_one(log, CMD_THRUST, "thrust command")
    acc = pick_one(log, ACC_CANDIDATES, "vertical acceleration")
    if allow_gaps:
        t, X, valid = log.uniform_masked([cmd, acc], rate_hz, t_span)
    else:
        t, X = log.uniform([cmd, acc], rate_hz, t_span)
        valid = np.ones(t.shape, dtype=bool)
    where = str(log.path or "log")
    check_finite(X, [cmd, acc], where)
    check_duration(t, min_duration_s + 2 * trim_s, "thrust-map estimation")
    prep = Prep(rate_hz=float(rate_hz or log.rate_hz), cutoff_hz=cutoff_hz)
    T = X[:, 0]
    f = X[:, 1] * GRAVITY if acc == FN.ACC_BODY[2] else (X[:, 1] + 1.0) * GRAVITY
    mask = (t >= t[0] + trim_s) & (t <= t[-1] - trim_s) & (T >= thrust_min) & valid
    if mask.sum() < min_duration_s * prep.rate_hz:
        raise EstimationError(f"{where}: only {mask.sum() / prep.rate_hz:.2f} s in flight "
                              f"(thrust >= {thrust_min}); need {min_duration_s:.1f} s")
    sd = float(np.std(T[mask]))
    if sd < min_cmd_std:
        raise EstimationError(f"{where}: no thrust excitation ({cmd} std {sd:.1f} < "
                              f"{min_cmd_std} motor units); fly thrust steps or altitude steps")
    tau_u, src = actuator_tau_for(log, tau, 0)
    ta = prep.A(T, tau_u)
    if acc_lpf_hz:
        ta = Prep(prep.rate_hz, acc_lpf_hz).H(ta)
    cmd_fa = prep.H(ta)
    acc_f = prep.H(f)
    x, y = prep.D(cmd_fa)[mask], prep.D(acc_f)[mask]
    fit = ols_hac(x, y, int(np.ceil(2.0 * prep.rate_hz / cutoff_hz)))
    k, ci = float(fit.theta[0]), float(fit.ci95[0])
    if not (k > 0 and ci / k <= max_rel_ci):
        raise EstimationError(f"{where}: thrust map not identifiable (K_cmd = {k:.3g} ± {ci:.2g})")
    return ThrustMapResult(k, ci, fit.r2, tau_u, src, cmd, acc, fit, t[mask], acc_f[mask],
                           cmd_fa[mask])
