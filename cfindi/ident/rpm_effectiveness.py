"""G1/G2 from measured rotor speed (RPM deck): thrust, drag torque ∝ ω², spin-up torque ∝ dω/dt.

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
   gyro's low-pass like the rates): G1 from Δĉ, G2 from dĉ_yaw/dt (IV fit, see below).
   ĉ = ω²/c makes dĉ/dt = 2ω·ω̇/c, i.e. G2 linearised at the flown rotor speed, as the
   firmware's G2 per command unit is.

Faulty RPM channels (cfindi.ident.rpm's checks) make the method refuse: it needs all four.

Errors in variables: ĉ carries the RPM deck's noise into the *regressors*, which attenuates
OLS (synthetic logs with 60 rpm noise: G1 −11 % to −18 %, −0.3 % with noise-free rpm). The fit
is therefore instrumental-variable (cfindi.ident.ls.iv_hac): the same features computed from the
PWM commands through A'(τ) are the instruments — correlated with the true rotor state, not with
the RPM noise; an error in τ costs efficiency, not bias. Intervals are Newey-West (no bootstrap).
"""
from __future__ import annotations

import numpy as np

from cfindi import frames
from cfindi.errors import EstimationError, LogFormatError
from cfindi.fw import ident_names as FN
from cfindi.ident.effectiveness import AXES, EffectivenessResult, _axis_result, _features, _stack
from cfindi.ident.ls import iv_hac
from cfindi.ident.motors import invert_mixer, motor_commands
from cfindi.ident.rpm import estimate_tau_rpm, has_rpm
from cfindi.ident.signals import (GYRO, Prep, body_rates, ensure_commands, lag, pick,
                                  segment_rows)
from cfindi.logs import FlightLog
from cfindi.logs.segments import segment_log

#: actuator model for the measured rotor state: the shortest lag the model takes [s]
#: (A' with τ = 0.1 ms is the identity up to the firmware form's one-sample step)
TAU_MEASURED = 1e-4


def _rpm_tau(log: FlightLog) -> float:
    """The PWM -> rotor-speed lag [s] from the RPM deck; refuses a log with a faulty channel."""
    r = estimate_tau_rpm(log)
    if r.faulty:
        raise EstimationError(f"{log.path or 'flight log'}: RPM channel(s) faulty "
                              f"({', '.join(f'{k}: {v}' for k, v in r.faulty.items())}); "
                              f"identification from rotor speed needs all four")
    return r.tau


def rotor_speed_commands(log: FlightLog, tau: float | None = None
                         ) -> tuple[np.ndarray, np.ndarray, float]:
    """(time [s], (N, 4) measured command-equivalents ĉ_i = ω_i²/c [motor units], c).

    ``tau`` [s] the PWM → rotor-speed lag for the scale fit (default: from the RPM deck)."""
    if not has_rpm(log):
        raise LogFormatError(f"{log.path or 'flight log'}: no RPM-deck columns "
                             f"({', '.join(FN.RPM)})")
    if tau is None:
        tau = _rpm_tau(log)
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
                               cutoff_hz: float = 8.0, rate_hz: float | None = None,
                               t_span: tuple[float, float] | None = None, trim_s: float = 0.5,
                               min_duration_s: float = 3.0, thrust_min: float = 1000.0,
                               max_rel_ci: float = 0.5, coupled: bool = True,
                               gyro_lpf_hz: float | None = None) -> EffectivenessResult:
    """G1 (all axes) and G2 (yaw) from measured rotor speed, eq 3.10 with the measured ĉ as
    regressors and, as instruments, the same features from the PWM commands through A'(τ)
    (τ from the RPM deck unless given): an IV fit, because the RPM deck's noise is in the
    regressors. Newey-West 95 % intervals. Errors as estimate_effectiveness."""
    if tau is None:
        tau = _rpm_tau(log)
    t, C, c = rotor_speed_commands(log, tau)
    R = invert_mixer(C)
    log2, inputs, warnings = ensure_commands(log, vbat_filtered=False)
    idx = np.searchsorted(log2.time, t)
    cols = dict(log2.columns)
    for k, name in enumerate(_MEASURED):
        v = np.full(log2.time.shape, np.nan)
        v[idx] = R[:, k]
        cols[name] = v
    log2 = FlightLog(log2.time, cols, log2.meta, log2.path, log2.kind, log2.truncated)
    rate_cols = pick(log2, GYRO, "body-rate")
    names = list(rate_cols) + list(FN.DERIVED_RPY) + list(_MEASURED[1:]) + [FN.DERIVED_THRUST]
    where = f"{log.path or 'log'}"
    seg = segment_log(log2, names, rate_hz, t_span, min_s=2 * trim_s + 0.2)
    if not seg.segments:
        raise EstimationError(f"{where}: no gap-free segment long enough")
    prep = Prep(rate_hz=seg.rate_hz, cutoff_hz=cutoff_hz)
    Wd, XX, ZZ, tt = [], [], [], []
    for _si, ts, X, keep in segment_rows(seg, trim_s):
        m = keep & (X[:, 9] >= thrust_min)
        if not m.any():
            continue
        omega = body_rates(rate_cols, X[:, 0:3])
        w_dd, uz = _features(prep, omega, X[:, 3:6], [tau] * 3, gyro_lpf_hz)
        _, ux = _features(prep, omega, X[:, 6:9], [TAU_MEASURED] * 3, gyro_lpf_hz)
        XX.append([d[m] for d in ux] + [prep.D(ux[2])[m]])
        ZZ.append([d[m] for d in uz] + [prep.D(uz[2])[m]])
        Wd.append(w_dd[m])
        tt.append(ts[m])
    n_rows = sum(x.shape[0] for x in tt)
    if n_rows < min_duration_s * prep.rate_hz:
        raise EstimationError(f"{where}: only {n_rows / prep.rate_hz:.2f} s in flight in gap-free "
                              f"segments; need {min_duration_s:.1f} s")
    cat = lambda F: [np.concatenate([f[i] for f in F]) for i in range(4)]  # noqa: E731
    ux_all, uz_all = cat(XX), cat(ZZ)
    w_all, t_all = np.concatenate(Wd), np.concatenate(tt)
    lags = int(np.ceil(2.0 * prep.rate_hz / cutoff_hz))
    axes = []
    for i, ax in enumerate(AXES):
        Xd, Zd, y = _stack(ux_all, i, coupled), _stack(uz_all, i, coupled), w_all[:, i]
        fit = iv_hac(Xd, Zd, y, lags)
        axes.append(_axis_result(ax, i, fit, fit.ci95.copy(), TAU_MEASURED,
                                 f"measured rotor speed (instruments: PWM through A' τ = "
                                 f"{tau * 1e3:.1f} ms)", t_all, Xd, y, coupled, max_rel_ci,
                                 (float("nan"), float("nan")), where))
    for a in axes:
        warnings += a.warnings
    inputs = {"method": "measured rotor speed (RPM deck): ĉ_i = ω_i²/c, inverse legacy mixer, "
                        "no actuator lag; IV with the PWM-path features as instruments",
              "rpm_columns": list(FN.RPM), "scale_c_rad2_s2_per_unit": c,
              "pwm_columns": (inputs or {}).get("pwm_columns"), "tau_instruments_s": tau}
    return EffectivenessResult(axes, prep.rate_hz, cutoff_hz,
                               {"rates": list(rate_cols), "commands": list(_MEASURED[1:]),
                                "thrust": [FN.DERIVED_THRUST]}, seg.report(), inputs,
                               warnings, "Newey-West (IV)")


#: measured thrust/roll/pitch/yaw in motor units (internal columns)
_MEASURED = ("derived.rpm_thrust", "derived.rpm_roll", "derived.rpm_pitch", "derived.rpm_yaw")
