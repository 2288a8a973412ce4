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
3. eq 3.10 on these with no actuator model at all (the measured state, filtered by H and the
   gyro's low-pass like the rates): G1 from Δĉ, G2 from dĉ_yaw/dt (IV fit, see below). Not
   even A''s one-sample step: the RPM row is the rotor state at that row's time, and a
   one-sample (2 ms) delay of the regressor biased G2 by G1_r·2 ms ≈ +12 % (was +12-15 %).
   ĉ = ω²/c makes dĉ/dt = 2ω·ω̇/c, i.e. G2 linearised at the flown rotor speed, as the
   firmware's G2 per command unit is.

Faulty RPM channels (cfindi.ident.rpm's checks) make the method refuse: it needs all four.

Errors in variables: ĉ carries the RPM deck's noise into the *regressors*, which attenuates
OLS (synthetic logs with 60 rpm noise: G1 −11 % to −18 %, −0.3 % with noise-free rpm). The fit
is therefore instrumental-variable (cfindi.ident.ls.iv_hac): the same features computed from the
PWM commands through A'(τ) are the instruments — correlated with the true rotor state, not with
the RPM noise; an error in τ costs efficiency, not bias.

Intervals: a block bootstrap of the IV fit over 1 s blocks (cfindi.ident.uncertainty) with τ
redrawn from its PWM → RPM interval (it moves the instruments and the unit scale c), never
narrower than Newey-West; Newey-West alone when the log has fewer than 8 blocks.
"""
from __future__ import annotations

import numpy as np

from cfindi import frames
from cfindi.errors import EstimationError, LogFormatError
from cfindi.fw import ident_names as FN
from cfindi.ident.effectiveness import (AXES, MIN_BLOCKS, EffectivenessResult, _axis_result,
                                        _check_tau, _features, _stack, bootstrap_blocks,
                                        short_log_warning)
from cfindi.ident.ls import iv_hac
from cfindi.ident.motors import invert_mixer, motor_commands
from cfindi.ident.rpm import estimate_tau_rpm, has_rpm
from cfindi.ident.signals import (GYRO, Prep, body_rates, ensure_commands, lag, pick,
                                  segment_rows)
from cfindi.ident.uncertainty import block_bootstrap, tau_grid
from cfindi.logs import FlightLog
from cfindi.logs.segments import segment_log

#: actuator model of the measured rotor state: none (τ = 0, see _features)
TAU_MEASURED = 0.0


def _rpm_tau(log: FlightLog) -> tuple[float, float]:
    """The PWM -> rotor-speed lag and its 95 % half-width [s] from the RPM deck; refuses a
    log with a faulty channel."""
    r = estimate_tau_rpm(log)
    if r.faulty:
        raise EstimationError(f"{log.path or 'flight log'}: RPM channel(s) faulty "
                              f"({', '.join(f'{k}: {v}' for k, v in r.faulty.items())}); "
                              f"identification from rotor speed needs all four")
    return r.tau, r.tau_ci95


def _rotor_state(log: FlightLog) -> tuple[np.ndarray, np.ndarray, np.ndarray, list, float]:
    """(time [s], (N, 4) commands from PWM, (N, 4) ω² [rad²/s²], valid runs, dt [s])."""
    if not has_rpm(log):
        raise LogFormatError(f"{log.path or 'flight log'}: no RPM-deck columns "
                             f"({', '.join(FN.RPM)})")
    t_m, M, _ = motor_commands(log, vbat_filtered=False)
    W = np.column_stack([np.interp(t_m, *log.series(n), left=np.nan, right=np.nan)
                         for n in FN.RPM])
    w2 = frames.rpm_to_rad_s(W) ** 2
    ok = np.all(np.isfinite(M), axis=1) & np.all(np.isfinite(w2), axis=1)
    idx = np.flatnonzero(ok)
    if idx.size < 100:
        raise EstimationError(f"{log.path or 'flight log'}: too few rows with PWM and rotor "
                              f"speed ({idx.size})")
    # the lag runs over contiguous valid rows only (NaN rows restart it)
    runs = [r for r in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1) if r.size >= 10]
    return t_m, M, w2, runs, float(np.median(np.diff(t_m)))


def _scale(M: np.ndarray, w2: np.ndarray, runs: list, dt: float, tau: float, where: str) -> float:
    """The unit scale c [(rad/s)² per motor unit]: ω² ≈ c·A'_τ(√cmd)², on levels."""
    num = den = 0.0
    for r in runs:
        s = np.sqrt(np.maximum(M[r], 0.0))
        pred = (lag(tau, dt, s - s[:1]) + s[:1]) ** 2
        num += float(np.sum(w2[r] * pred))
        den += float(np.sum(pred * pred))
    c = num / den if den > 0 else float("nan")
    if not c > 0:
        raise EstimationError(f"{where}: rotor speed does not follow PWM")
    return c


def rotor_speed_commands(log: FlightLog, tau: float | None = None
                         ) -> tuple[np.ndarray, np.ndarray, float]:
    """(time [s], (N, 4) measured command-equivalents ĉ_i = ω_i²/c [motor units], c).

    ``tau`` [s] the PWM → rotor-speed lag for the scale fit (default: from the RPM deck)."""
    t_m, M, w2, runs, dt = _rotor_state(log)
    if tau is None:
        tau = _rpm_tau(log)[0]
    c = _scale(M, w2, runs, dt, tau, log.path or "flight log")
    return t_m, w2 / c, c


def estimate_effectiveness_rpm(log: FlightLog, *, tau: float | None = None,
                               tau_ci95: float | None = None,
                               cutoff_hz: float = 8.0, rate_hz: float | None = None,
                               t_span: tuple[float, float] | None = None, trim_s: float = 0.5,
                               min_duration_s: float = 3.0, thrust_min: float = 1000.0,
                               max_rel_ci: float = 0.5, coupled: bool = True,
                               gyro_lpf_hz: float | None = None, bootstrap: int = 200,
                               block_s: float = 1.0, seed: int = 0) -> EffectivenessResult:
    """G1 (all axes) and G2 (yaw) from measured rotor speed, eq 3.10 with the measured ĉ as
    regressors and, as instruments, the same features from the PWM commands through A'(τ)
    (τ [s] and its 95 % half-width ``tau_ci95`` [s] from the RPM deck unless given): an IV
    fit, because the RPM deck's noise is in the regressors. 95 % intervals from a block
    bootstrap (``bootstrap`` replicates of ``block_s`` [s] blocks, τ redrawn; 0 = Newey-West
    only), never narrower than Newey-West. Errors as estimate_effectiveness."""
    where = f"{log.path or 'log'}"
    _check_tau(tau, tau_ci95)
    if tau is None:
        tau, tau_ci95 = _rpm_tau(log)
    t, M, w2, runs, dt_m = _rotor_state(log)
    c = _scale(M, w2, runs, dt_m, tau, where)
    R = invert_mixer(w2 / c)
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
    seg = segment_log(log2, names, rate_hz, t_span, min_s=2 * trim_s + 0.2)
    if not seg.segments:
        raise EstimationError(f"{where}: no gap-free segment long enough")
    prep = Prep(rate_hz=seg.rate_hz, cutoff_hz=cutoff_hz)
    grid = (tau_grid(tau, None if tau_ci95 is None else tau_ci95 / 1.96) if bootstrap
            else np.array([]))
    Wd, XX, ZZ, tt, segi = [], [], [], [], []
    ZJ: list[list[list[np.ndarray]]] = [[] for _ in grid]
    for si, ts, X, keep in segment_rows(seg, trim_s):
        m = keep & (X[:, 9] >= thrust_min)
        if not m.any():
            continue
        omega = body_rates(rate_cols, X[:, 0:3])
        w_dd, uz = _features(prep, omega, X[:, 3:6], [tau] * 3, gyro_lpf_hz)
        _, ux = _features(prep, None, X[:, 6:9], [TAU_MEASURED] * 3, gyro_lpf_hz)
        XX.append([d[m] for d in ux] + [prep.D(ux[2])[m]])
        ZZ.append([d[m] for d in uz] + [prep.D(uz[2])[m]])
        for j, tj in enumerate(grid):
            _, zj = _features(prep, None, X[:, 3:6], [float(tj)] * 3, gyro_lpf_hz)
            ZJ[j].append([d[m] for d in zj] + [prep.D(zj[2])[m]])
        Wd.append(w_dd[m])
        tt.append(ts[m])
        segi.append(np.full(int(m.sum()), si))
    n_rows = sum(x.shape[0] for x in tt)
    if n_rows < min_duration_s * prep.rate_hz:
        raise EstimationError(f"{where}: only {n_rows / prep.rate_hz:.2f} s in flight in gap-free "
                              f"segments; need {min_duration_s:.1f} s")
    cat = lambda F: [np.concatenate([f[i] for f in F]) for i in range(4)]  # noqa: E731
    ux_all, uz_all = cat(XX), cat(ZZ)
    w_all, t_all = np.concatenate(Wd), np.concatenate(tt)
    blocks, block_s, short = bootstrap_blocks(t_all, np.concatenate(segi), block_s)
    use_bs = bool(bootstrap) and np.unique(blocks).size >= MIN_BLOCKS
    if use_bs:   # ĉ = ω²/c(τ): a replicate drawn at τ_j has its θ scaled by c(τ_j)/c(τ̂)
        z_grid = [cat(z) for z in ZJ]
        gains = np.array([_scale(M, w2, runs, dt_m, float(tj), where) / c for tj in grid])
    lags = int(np.ceil(2.0 * prep.rate_hz / cutoff_hz))
    axes = []
    ci_method = "Newey-West (IV)"
    for i, ax in enumerate(AXES):
        Xd, Zd, y = _stack(ux_all, i, coupled), _stack(uz_all, i, coupled), w_all[:, i]
        fit = iv_hac(Xd, Zd, y, lags)
        ci = fit.ci95.copy()
        halves = (float("nan"), float("nan"))
        if use_bs:
            bs = block_bootstrap([Xd] * len(grid), y, blocks, n_boot=bootstrap, seed=seed + i,
                                 instruments=[_stack(z, i, coupled) for z in z_grid],
                                 gains=gains)
            ci = np.maximum(bs.ci95, fit.ci95)
            ci_method = (f"block bootstrap of the IV fit ({bootstrap} replicates, "
                         f"{block_s:g} s blocks" + (", τ redrawn)" if tau_ci95 else ")"))
            ub = np.unique(blocks)
            first = np.isin(blocks, ub[: ub.size // 2])
            halves = tuple(float(np.linalg.solve(Zd[s].T @ Xd[s], Zd[s].T @ y[s])[0])
                           for s in (first, ~first))
        axes.append(_axis_result(ax, i, fit, ci, TAU_MEASURED,
                                 f"measured rotor speed (instruments: PWM through A' τ = "
                                 f"{tau * 1e3:.1f} ms)", t_all, Xd, y, coupled, max_rel_ci,
                                 halves, where))
    for a in axes:
        warnings += a.warnings
    warnings += short_log_warning(bootstrap, blocks, block_s, short)
    inputs = {"method": "measured rotor speed (RPM deck): ĉ_i = ω_i²/c, inverse legacy mixer, "
                        "no actuator lag; IV with the PWM-path features as instruments",
              "rpm_columns": list(FN.RPM), "scale_c_rad2_s2_per_unit": c,
              "pwm_columns": (inputs or {}).get("pwm_columns"), "tau_instruments_s": tau,
              "tau_instruments_ci95_s": tau_ci95}
    return EffectivenessResult(axes, prep.rate_hz, cutoff_hz,
                               {"rates": list(rate_cols), "commands": list(_MEASURED[1:]),
                                "thrust": [FN.DERIVED_THRUST]}, seg.report(), inputs,
                               warnings, ci_method)


#: measured thrust/roll/pitch/yaw in motor units (internal columns)
_MEASURED = ("derived.rpm_thrust", "derived.rpm_roll", "derived.rpm_pitch", "derived.rpm_yaw")
