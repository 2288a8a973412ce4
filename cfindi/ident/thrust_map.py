"""Thrust mapping T/m = K_cmd·T_cmd by least squares, thesis eqs 3.13-3.17 (Fig 3-8).

Eq 3.17 differentiates the vertical acceleration and the actuator-filtered command:
v̈ = K_cmd·Ṫ_cmd,a. We use the accelerometer's specific force along body z, f = acc.z·g, which
*is* the thrust per mass (no gravity, no attitude projection, so roll/pitch motion does not
matter); ``stateEstimate.az`` (world, gravity removed, + up) is the fallback and is valid only
near level flight. Both sides get the same filter H and one derivative (bias removal):

    d/dt H·f = K_cmd · d/dt H·A'·T_cmd.

K_cmd is in (m/s²) per motor unit, the unit of the firmware's compile-time ``K_thr`` = 2.473e-4.

From motor PWM (no logged command, as on real µSD logs) two things follow the vehicle's physics rather than
the firmware's bookkeeping: (1) each motor's command-equivalent is the thrust of PWM x the
*measured* battery voltage (the cell sags with load within ms, the firmware's compensation
follows with a ~100 ms filter: on the mock flight K_cmd came out −15 % with the firmware-filtered
voltage); (2) the lag A' acts on the rotor speed, ω ∝ √cmd per motor, and the thrust is its
square (a lag on the collective command instead: −2 %). Measured in docs/identification.md.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cfindi.errors import EstimationError
from cfindi.fw import ident_names as FN
from cfindi.fw import names as _fwn
from cfindi.ident.ls import LsFit, ols_hac
from cfindi.ident.signals import (CMD_THRUST, GRAVITY, Prep, actuator_tau_for, check_duration,
                                  ensure_commands, pick_one, segment_rows)
from cfindi.logs import FlightLog
from cfindi.logs.segments import segment_log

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
    gaps: dict = field(default_factory=dict)
    inputs: dict | None = None
    warnings: list[str] = field(default_factory=list)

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
                "tau_source": self.tau_source, "gaps": self.gaps, "inputs": self.inputs,
                "warnings": self.warnings}


def estimate_thrust_map(log: FlightLog, *, tau: float | None = None, cutoff_hz: float = 8.0,
                        rate_hz: float | None = None, t_span: tuple[float, float] | None = None,
                        trim_s: float = 0.5, min_duration_s: float = 3.0,
                        thrust_min: float = 1000.0, min_cmd_std: float = 100.0,
                        max_rel_ci: float = 0.2, allow_gaps: bool = True,
                        acc_lpf_hz: float | None = None) -> ThrustMapResult:
    """Estimate K_cmd from the thrust command and the measured specific force (eq 3.17).

    The log is split at gaps into segments that are filtered and differentiated separately and
    fitted jointly (``allow_gaps`` is kept for compatibility). Without a thrust command column
    the collective command is reconstructed from motor PWM (cfindi.ident.motors).
    ``acc_lpf_hz``: the accelerometer's own low-pass (real Crazyflie: 30 Hz), applied to the
    command side too (K ≈ 1.5 % low without it). A K_cmd ≤ 0 or with an interval wider than
    ``max_rel_ci`` is an EstimationError (nothing uploadable either way)."""
    log, inputs, warnings = ensure_commands(log, vbat_filtered=False)
    cmd = pick_one(log, CMD_THRUST, "thrust command")
    acc = pick_one(log, ACC_CANDIDATES, "vertical acceleration")
    where = str(log.path or "log")
    per_motor = cmd == FN.DERIVED_THRUST
    if per_motor:
        log = _with_motor_commands(log)
    names = [cmd, acc] + (list(_MOTOR_CMD) if per_motor else [])
    seg = segment_log(log, names, rate_hz, t_span, min_s=2 * trim_s + 0.2)
    if not seg.segments:
        check_duration(np.array([0.0]), min_duration_s + 2 * trim_s,
                       "thrust-map estimation (no gap-free segment long enough)")
    prep = Prep(rate_hz=seg.rate_hz, cutoff_hz=cutoff_hz)
    tau_u, src = actuator_tau_for(log, tau, 0)
    xs, ys, ts, Ts, afs, cfs = [], [], [], [], [], []
    for _, t, X, keep in segment_rows(seg, trim_s):
        T = X[:, 0]
        f = X[:, 1] * GRAVITY if acc == FN.ACC_BODY[2] else (X[:, 1] + 1.0) * GRAVITY
        m = keep & (T >= thrust_min)
        if not m.any():
            continue
        if per_motor:     # lag on the rotor speed (ω ∝ √cmd), thrust its square
            ta = np.mean(prep.A(np.sqrt(np.maximum(X[:, 2:6], 0.0)), tau_u) ** 2, axis=1)
        else:
            ta = prep.A(T, tau_u)
        if acc_lpf_hz:
            ta = Prep(prep.rate_hz, acc_lpf_hz).H(ta)
        cmd_fa, acc_f = prep.H(ta), prep.H(f)
        xs.append(prep.D(cmd_fa)[m])
        ys.append(prep.D(acc_f)[m])
        ts.append(t[m])
        Ts.append(T[m])
        afs.append(acc_f[m])
        cfs.append(cmd_fa[m])
    n = sum(x.size for x in xs)
    if n < min_duration_s * prep.rate_hz:
        raise EstimationError(f"{where}: only {n / prep.rate_hz:.2f} s in flight in gap-free "
                              f"segments (thrust >= {thrust_min}); need {min_duration_s:.1f} s")
    sd = float(np.std(np.concatenate(Ts)))
    if sd < min_cmd_std:
        raise EstimationError(f"{where}: no thrust excitation ({cmd} std {sd:.1f} < "
                              f"{min_cmd_std} motor units); fly thrust steps or altitude steps")
    fit = ols_hac(np.concatenate(xs), np.concatenate(ys),
                  int(np.ceil(2.0 * prep.rate_hz / cutoff_hz)))
    k, ci = float(fit.theta[0]), float(fit.ci95[0])
    if not (k > 0 and ci / k <= max_rel_ci):
        raise EstimationError(f"{where}: thrust map not identifiable (K_cmd = {k:.3g} ± {ci:.2g})")
    if fit.r2 < 0.3:
        warnings.append(f"poor fit (R² {fit.r2:.2f} < 0.3)")
    return ThrustMapResult(k, ci, fit.r2, tau_u, src, cmd, acc, fit, np.concatenate(ts),
                           np.concatenate(afs), np.concatenate(cfs), seg.report(), inputs,
                           warnings)


#: per-motor command-equivalents at the measured battery voltage (internal columns)
_MOTOR_CMD = tuple(f"derived.cmd_m{i}" for i in range(1, 5))


def _with_motor_commands(log: FlightLog) -> FlightLog:
    """``log`` plus the per-motor command-equivalents of PWM x measured voltage (NaN where not
    invertible), for the rotor-speed-domain lag."""
    from cfindi.ident.motors import motor_commands

    t, M, _ = motor_commands(log, vbat_filtered=False)
    idx = np.searchsorted(log.time, t)
    cols = dict(log.columns)
    for k, name in enumerate(_MOTOR_CMD):
        v = np.full(log.time.shape, np.nan)
        v[idx] = M[:, k]
        cols[name] = v
    return FlightLog(log.time, cols, log.meta, log.path, log.kind, log.truncated)
