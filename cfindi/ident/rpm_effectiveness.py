"""G1/G2 from measured rotor speed (RPM deck): thrust and drag torque ∝ ω², spin-up torque ∝ dω/dt.

The motor PWM path (cfindi.ident.effectiveness with commands from cfindi.ident.motors) needs the
actuator model A'(τ) to know where the rotors are; G1 comes out nearly proportional to the
assumed τ. With an RPM deck the rotor state is measured, so no τ enters the regressors:

1. per motor i the command-equivalent of its thrust, ĉ_i = ω_i²/c (thrust ∝ ω², and the
   firmware's battery compensation makes the command ∝ thrust). The one scale c [(rad/s)² per
   motor unit] is fitted on levels over all good channels, ω_i² ≈ c·A'_τ(√cmd_i)², with the
   commands from PWM at the measured battery voltage (τ from the RPM deck); it fixes units only,
   so an error in τ moves it by a fraction of a percent;
2. ĉ_i (firmware motor order M1 front-right, M2 rear-right, M3 rear-left, M4 front-left, the
   order of ``rpm.m1..m4`` and ``pwm.m1..m4``) through the inverse legacy mixer: measured
   roll/pitch/yaw/thrust in motor units;
3. eq 3.10 on these with no actuator lag (τ → 0; the measured state, filtered by H and the
   gyro's low-pass like the rates): G1 from Δĉ, G2 from dĉ_yaw/dt. ĉ = ω²/c makes
   dĉ/dt = 2ω·ω̇/c, i.e. G2 linearised at the flown rotor speed, as the firmware's G2 per
   command unit is.

Faulty RPM channels (cfindi.ident.rpm's checks) make the method refuse: it needs all four.

NOT IN USE (removed in the next commit, kept in history for whoever continues): the measured
ĉ carries the RPM deck's noise into the *regressors*, so OLS is attenuated (errors in
variables): synthetic logs (60 rpm noise) G1 −11 % to −18 % at the 8 Hz default, −0.3 % with
noise-free rpm; a 3 Hz cutoff helps synthetic logs (within 2.5 %) but the mock flight's pitch
is then −5.9 %. Needs an instrumental-variable fit (PWM-path regressors as instruments) inside
the effectiveness estimator. See docs/identification.md.
"""
from __future__ import annotations

import numpy as np

from cfindi import frames
from cfindi.errors import EstimationError, LogFormatError
from cfindi.fw import ident_names as FN
from cfindi.ident.effectiveness import EffectivenessResult, estimate_effectiveness
from cfindi.ident.motors import invert_mixer, motor_commands
from cfindi.ident.rpm import estimate_tau_rpm, has_rpm
from cfindi.ident.signals import lag
from cfindi.logs import FlightLog

#: actuator model for the measured rotor state: the shortest lag the model takes [s]
#: (A' with τ = 0.1 ms is the identity up to the firmware form's one-sample step)
TAU_MEASURED = 1e-4


def rotor_speed_commands(log: FlightLog, tau: float | None = None
                         ) -> tuple[np.ndarray, np.ndarray, float]:
    """(time [s], (N, 4) measured command-equivalents ĉ_i = ω_i²/c [motor units], c).

    ``tau`` [s] the PWM → rotor-speed lag for the scale fit (default: from the RPM deck)."""
    if not has_rpm(log):
        raise LogFormatError(f"{log.path or 'flight log'}: no RPM-deck columns "
                             f"({', '.join(FN.RPM)})")
    if tau is None:
        r = estimate_tau_rpm(log)
        if r.faulty:
            raise EstimationError(f"{log.path or 'flight log'}: RPM channel(s) faulty "
                                  f"({', '.join(f'{k}: {v}' for k, v in r.faulty.items())}); "
                                  f"identification from rotor speed needs all four")
        tau = r.tau
    t_m, M, _ = motor_commands(log, vbat_filtered=False)
    W = np.column_stack([np.interp(t_m, *log.series(n), left=np.nan, right=np.nan)
                         for n in FN.RPM])
    w2 = frames.rpm_to_rad_s(W) ** 2
    ok = np.all(np.isfinite(M), axis=1) & np.all(np.isfinite(w2), axis=1)
    # the lag runs over contiguous valid rows only (NaN rows restart it)
    pred = np.full(M.shape, np.nan)
    idx = np.flatnonzero(ok)
    if idx.size < 100:
        raise EstimationError(f"{log.path or 'flight log'}: too few rows with PWM and rotor "
                              f"speed ({idx.size})")
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    dt = float(np.median(np.diff(t_m)))
    for r in runs:
        if r.size < 10:
            continue
        s = np.sqrt(np.maximum(M[r], 0.0))
        pred[r] = (lag(tau, dt, s - s[:1]) + s[:1]) ** 2
    m = np.all(np.isfinite(pred), axis=1)
    c = float(np.sum(w2[m] * pred[m]) / np.sum(pred[m] ** 2))
    if not c > 0:
        raise EstimationError(f"{log.path or 'flight log'}: rotor speed does not follow PWM")
    return t_m, w2 / c, c


def estimate_effectiveness_rpm(log: FlightLog, *, tau: float | None = None,
                               **kwargs) -> EffectivenessResult:
    """G1 (all axes) and G2 (yaw) from measured rotor speed; ``kwargs`` as
    :func:`cfindi.ident.effectiveness.estimate_effectiveness` (its ``tau`` is fixed at
    TAU_MEASURED and not redrawn: the rotor state is measured)."""
    t, C, c = rotor_speed_commands(log, tau)
    R = invert_mixer(C)
    idx = np.searchsorted(log.time, t)
    drop = set(FN.PWM) | set(FN.MOTOR) | set(FN.CMD_RPY_INDI) | set(FN.CMD_RPY_PID) | {
        FN.CMD_THRUST_INDI, FN.CMD_THRUST_PID, FN.THRUST}
    cols = {k: v for k, v in log.columns.items() if k not in drop}
    for k, name in enumerate((FN.DERIVED_THRUST,) + FN.DERIVED_RPY):
        v = np.full(log.time.shape, np.nan)
        v[idx] = R[:, k]
        cols[name] = v
    kwargs.pop("tau_ci95", None)
    res = estimate_effectiveness(FlightLog(log.time, cols, log.meta, log.path, log.kind,
                                           log.truncated), tau=TAU_MEASURED, **kwargs)
    res.inputs = {"method": "measured rotor speed (RPM deck): ĉ_i = ω_i²/c, inverse legacy "
                            "mixer, no actuator lag", "rpm_columns": list(FN.RPM),
                  "scale_c_rad2_s2_per_unit": c}
    return res
