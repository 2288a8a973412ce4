"""Control effectiveness G1 (roll, pitch, yaw) and G2 (yaw) by least squares, thesis eqs 3.9-3.10.

Per axis, with the firmware's scalar model ω̇ = g1·u_a + G2·u̇_a (u_a the actuator state of the
legacy mixer input, motor units), the same filter H on both sides and one more derivative to remove
biases (eq 3.10):

    ω̈_f = G1·u̇_fa + G2·ü_fa,    ω_f = H·ω,  u_fa = H·A'·u.

G1 [rad/s² per motor unit] is the same number in SI and firmware units (``ctrlINDI.g1_*``). G2 in
SI is [rad/s² per (motor unit/s)]; the firmware's ``ctrlINDI.g2`` multiplies the change of the
increment per 2 ms step, so g2 = G2 / Ts = G2·500. G2 is estimated for yaw only (the firmware
has no roll/pitch G2; rotor spin-up torques act about z).

Real logs: the log is split into contiguous segments at gaps (cfindi.logs.segments) and every
segment is filtered and differentiated on its own; the rows of all segments are fitted jointly.
Intervals come from a block bootstrap that also redraws τ (cfindi.ident.uncertainty); an axis
whose G1 ≤ 0 or whose interval is wider than ``max_rel_ci`` is flagged unidentifiable (and a
G2 < 0 likewise), warned about, and left out of :meth:`EffectivenessResult.fw_params`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cfindi.errors import EstimationError
from cfindi.fw import ident_names as FN
from cfindi.ident.ls import LsFit, ols_hac
from cfindi.ident.signals import (CMD_RPY, CMD_THRUST, FW_RATE_HZ, GYRO, Prep, actuator_tau_for,
                                  body_rates, check_duration, ensure_commands, pick,
                                  segment_rows)
from cfindi.ident.uncertainty import block_bootstrap, block_ids, tau_grid
from cfindi.logs import FlightLog
from cfindi.logs.segments import segment_log

#: R² below this is a poor fit (warning)
R2_WARN = 0.3

AXES = ("p", "q", "r")
AXIS_NAMES = ("roll", "pitch", "yaw")


@dataclass
class AxisEffectiveness:
    """Fit of one axis; ``g2``/``g2_ci95`` only for yaw (NaN otherwise). ``g1_ci95`` is the
    bootstrap half-width when a bootstrap ran (``hac_ci95`` keeps the Newey-West one)."""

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
    identifiable: bool = True                    #: G1 usable as a firmware parameter
    g2_identifiable: bool = True                 #: (yaw) G2 usable
    warnings: list[str] = field(default_factory=list)
    hac_ci95: float = float("nan")
    halves: tuple[float, float] = (float("nan"), float("nan"))  #: G1 of 1st/2nd half blocks

    @property
    def g2_fw(self) -> float:
        """Firmware ``ctrlINDI.g2`` (per 2 ms step)."""
        return self.g2_si * FW_RATE_HZ

    @property
    def g2_fw_ci95(self) -> float:
        return self.g2_si_ci95 * FW_RATE_HZ


@dataclass
class EffectivenessResult:
    """G1/G2 of the three axes plus the settings used, gaps, inputs and warnings."""

    axes: list[AxisEffectiveness]
    rate_hz: float
    cutoff_hz: float
    columns: dict[str, list[str]]
    gaps: dict = field(default_factory=dict)
    inputs: dict | None = None
    warnings: list[str] = field(default_factory=list)
    ci_method: str = "Newey-West"

    def axis(self, name: str) -> AxisEffectiveness:
        return next(a for a in self.axes if a.axis == name)

    @property
    def unidentifiable(self) -> list[str]:
        """Firmware names of the estimates flagged unidentifiable (never uploadable)."""
        out = [FN.G1[AXES.index(a.axis)] for a in self.axes if not a.identifiable]
        if not self.axis("r").g2_identifiable:
            out.append(FN.G2)
        return out

    def fw_params(self) -> dict[str, float]:
        """Identifiable firmware parameter values (keys are firmware names)."""
        out = {FN.G1[AXES.index(a.axis)]: float(a.g1) for a in self.axes if a.identifiable}
        if self.axis("r").g2_identifiable:
            out[FN.G2] = float(self.axis("r").g2_fw)
        return out

    def to_dict(self) -> dict:
        """JSON-ready summary (SI and firmware units, 95 % intervals, R², flags, warnings)."""
        ax = {}
        for a in self.axes:
            d = {"G1": a.g1, "G1_ci95": a.g1_ci95, "G1_ci95_newey_west": a.hac_ci95,
                 "unit_G1": "rad/s^2 per motor unit", "r2": a.r2, "n": a.fit.n,
                 "tau_actuator_model_s": a.tau, "tau_source": a.tau_source,
                 "identifiable": a.identifiable, "G1_halves": list(a.halves)}
            if a.axis == "r":
                d.update(G2=a.g2_si, G2_ci95=a.g2_si_ci95, unit_G2="rad/s^2 per (motor unit/s)",
                         G2_identifiable=a.g2_identifiable)
            if a.coupling:
                d["G1_offdiagonal"] = {AXIS_NAMES[AXES.index(k)]: v for k, v in a.coupling.items()}
            ax[AXIS_NAMES[AXES.index(a.axis)]] = d
        fw = {FN.G1[AXES.index(a.axis)]: a.g1 for a in self.axes}
        fw[FN.G2] = self.axis("r").g2_fw
        ci = {FN.G1[AXES.index(a.axis)]: a.g1_ci95 for a in self.axes}
        ci[FN.G2] = self.axis("r").g2_fw_ci95
        bad = set(self.unidentifiable)
        return {"estimator": "effectiveness",
                "method": f"OLS on eq 3.10 per gap-free segment, {self.ci_method} 95 % CI",
                "rate_hz": self.rate_hz, "filter_cutoff_hz": self.cutoff_hz,
                "columns": self.columns, "si": ax, "gaps": self.gaps, "inputs": self.inputs,
                "warnings": self.warnings, "unidentifiable": sorted(bad),
                "firmware": {k: {"value": v, "ci95": ci[k], "uploadable": k not in bad}
                             for k, v in fw.items()}}


def _features(prep: Prep, omega: np.ndarray | None, u: np.ndarray, taus: list[float],
              gyro_lpf_hz: float | None) -> tuple[np.ndarray | None, list[np.ndarray]]:
    """ω̈_f (n, 3) and u̇_fa per axis for one segment; a τ of 0 means ``u`` already is the
    actuator state (measured rotor speed): no actuator model, not even its one-sample step.
    ``omega`` None: the command side only (ω̈_f is None; the τ-grid replicates reuse it)."""
    w_dd = None if omega is None else prep.D(prep.D(prep.H(omega)))
    uds = []
    for i in range(3):
        ua = prep.A(u[:, i], taus[i]) if taus[i] > 0 else np.asarray(u[:, i], dtype=float)
        if gyro_lpf_hz:
            ua = Prep(prep.rate_hz, gyro_lpf_hz).H(ua)
        uds.append(prep.D(prep.H(ua)))
    return w_dd, uds


def estimate_effectiveness(log: FlightLog, *, tau: float | None = None, cutoff_hz: float = 8.0,
                           rate_hz: float | None = None, t_span: tuple[float, float] | None = None,
                           trim_s: float = 0.5, min_duration_s: float = 3.0,
                           thrust_min: float = 1000.0, min_cmd_std: float = 20.0,
                           max_rel_ci: float = 0.5, coupled: bool = True,
                           allow_gaps: bool = True,
                           gyro_lpf_hz: float | None = None, tau_ci95: float | None = None,
                           bootstrap: int = 200, block_s: float = 1.0,
                           seed: int = 0) -> EffectivenessResult:
    """Estimate G1 (all axes) and G2 (yaw) from a flight log (eq 3.10).

    ``tau`` [s] is the actuator model time constant (default: the log's ``ctrlINDI.act_dyn_*``),
    ``tau_ci95`` [s] its 95 % half-width (then the bootstrap redraws τ). Rows with a thrust
    command below ``thrust_min`` are ignored (on the ground), as are ``trim_s`` seconds at both
    ends of every gap-free segment (filter start-up). Raises LogFormatError for missing columns
    and EstimationError if an axis is not excited (command std < ``min_cmd_std`` motor units).

    ``coupled`` (default): each axis is regressed on the commands of all three axes, so the
    off-diagonal terms of the full G1 (inertia products, asymmetries) are estimated alongside
    instead of biasing the diagonal when the commands are correlated (closed loop); the
    firmware uses only the diagonal. ``coupled=False`` is the per-axis eq 3.10 as printed.
    ``allow_gaps`` is kept for compatibility: gaps are always handled by segmenting.
    ``gyro_lpf_hz``: the rates passed a known 2nd-order Butterworth (real Crazyflie: 80 Hz);
    the commands get the same filter so both sides stay synchronised. ``bootstrap``: number of
    block-bootstrap replicates (``block_s`` [s] blocks; 0 = Newey-West intervals only).
    """
    _check_tau(tau, tau_ci95)
    log, inputs, warnings = ensure_commands(log)
    rate_cols = pick(log, GYRO, "body-rate")
    cmd_cols = pick(log, CMD_RPY, "roll/pitch/yaw command")
    thr = log.first_present(*CMD_THRUST)
    cols = list(rate_cols) + list(cmd_cols) + ([thr] if thr else [])
    where = f"{log.path or 'log'}"
    seg = segment_log(log, cols, rate_hz, t_span, min_s=2 * trim_s + 0.2)
    if not seg.segments:
        check_duration(np.array([0.0]), min_duration_s + 2 * trim_s,
                       "effectiveness estimation (no gap-free segment long enough)")
    prep = Prep(rate_hz=seg.rate_hz, cutoff_hz=cutoff_hz)
    taus = [actuator_tau_for(log, tau, i) for i in range(3)]
    grids = [tau_grid(taus[i][0], None if tau_ci95 is None else tau_ci95 / 1.96)
             for i in range(3)] if bootstrap else [np.array([]) for _ in range(3)]
    parts = segment_rows(seg, trim_s)
    tt, Wd, U, segi = [], [], [], []
    feats: list[list[list[np.ndarray]]] = [[] for _ in range(len(grids[0]))]
    main: list[list[np.ndarray]] = []
    for si, t, X, keep in parts:
        m = keep.copy()
        if thr:
            m &= X[:, 6] >= thrust_min
        if not m.any():
            continue
        omega, u = body_rates(rate_cols, X[:, 0:3]), X[:, 3:6]
        w_dd, uds = _features(prep, omega, u, [tp[0] for tp in taus], gyro_lpf_hz)
        main.append([d[m] for d in uds] + [prep.D(uds[2])[m]])
        for j in range(len(grids[0])):
            _, udj = _features(prep, None, u, [g[j] for g in grids], gyro_lpf_hz)
            feats[j].append([d[m] for d in udj] + [prep.D(udj[2])[m]])
        tt.append(t[m])
        Wd.append(w_dd[m])
        U.append(u[m])
        segi.append(np.full(int(m.sum()), si))
    n_rows = sum(x.shape[0] for x in tt)
    if n_rows < min_duration_s * prep.rate_hz:
        raise EstimationError(f"{where}: only {n_rows / prep.rate_hz:.2f} s in flight in gap-free "
                              f"segments (thrust >= {thrust_min}); need {min_duration_s:.1f} s")
    t_all, w_all, u_all = np.concatenate(tt), np.concatenate(Wd), np.concatenate(U)
    seg_all = np.concatenate(segi)
    lags = int(np.ceil(2.0 * prep.rate_hz / cutoff_hz))

    def cat(fs: list[list[np.ndarray]], i: int) -> list[np.ndarray]:
        return [np.concatenate([f[i] for f in fs]) for i in range(i)]

    ud_main = cat(main, 4)
    for i in range(3):
        sd = float(np.std(u_all[:, i]))
        if sd < min_cmd_std:
            raise EstimationError(f"{where}: no excitation on the {AXIS_NAMES[i]} axis "
                                  f"({cmd_cols[i]} std {sd:.1f} < {min_cmd_std} motor units); "
                                  f"fly doublets or chirps (cfindi.ident.manoeuvres)")
    blocks, block_s, short = bootstrap_blocks(t_all, seg_all, block_s)
    ci_method = "Newey-West"
    axes = []
    for i, ax in enumerate(AXES):
        tau_i, src = taus[i]
        R = _stack(ud_main, i, coupled)
        y = w_all[:, i]
        fit = ols_hac(R, y, lags)
        ci = fit.ci95.copy()
        halves = (float("nan"), float("nan"))
        if bootstrap and np.unique(blocks).size >= MIN_BLOCKS:
            regs = [_stack(cat(fj, 4), i, coupled) for fj in feats]
            bs = block_bootstrap(regs, y, blocks, n_boot=bootstrap, seed=seed + i)
            ci = np.maximum(bs.ci95, fit.ci95)
            ci_method = (f"block bootstrap ({bootstrap} replicates, {block_s:g} s blocks, "
                         f"τ redrawn)" if tau_ci95 else
                         f"block bootstrap ({bootstrap} replicates, {block_s:g} s blocks)")
            ub = np.unique(blocks)
            first = np.isin(blocks, ub[: ub.size // 2])
            halves = tuple(float(np.linalg.lstsq(R[s], y[s], rcond=None)[0][0])
                           for s in (first, ~first))
        axes.append(_axis_result(ax, i, fit, ci, tau_i, src, t_all, R, y, coupled, max_rel_ci,
                                 halves, where))
    for a in axes:
        warnings += a.warnings
    warnings += short_log_warning(bootstrap, blocks, block_s, short)
    return EffectivenessResult(axes, prep.rate_hz, cutoff_hz,
                               {"rates": list(rate_cols), "commands": list(cmd_cols),
                                "thrust": [thr] if thr else []},
                               seg.report(), inputs, warnings, ci_method)


#: fewest bootstrap blocks for a block bootstrap (else Newey-West intervals only)
MIN_BLOCKS = 8
#: block length [s] a short log falls back to (≥ 2× the HAC lag window of 0.25 s at 8 Hz)
SHORT_BLOCK_S = 0.5


def bootstrap_blocks(t: np.ndarray, seg: np.ndarray, block_s: float
                     ) -> tuple[np.ndarray, float, bool]:
    """(block index per row, block length used [s], True if shortened): ``block_s`` blocks,
    or SHORT_BLOCK_S ones when the log has fewer than MIN_BLOCKS of ``block_s``."""
    blocks = block_ids(t, seg, block_s)
    if np.unique(blocks).size >= MIN_BLOCKS or block_s <= SHORT_BLOCK_S:
        return blocks, block_s, False
    return block_ids(t, seg, SHORT_BLOCK_S), SHORT_BLOCK_S, True


def short_log_warning(bootstrap: int, blocks: np.ndarray, block_s: float,
                      shortened: bool = False) -> list[str]:
    """The warning for a log too short for the bootstrap as asked (shorter blocks, or none)."""
    nb = int(np.unique(blocks).size)
    if not bootstrap:
        return []
    if nb < MIN_BLOCKS:
        return [f"intervals are Newey-West only: {nb} blocks of {block_s:g} s in the gap-free "
                f"segments, the block bootstrap needs {MIN_BLOCKS}; they cover noise only (no "
                f"τ, no coloured-residual or model error) and can be narrower than the real "
                f"error"]
    if shortened:
        return [f"short log: the block bootstrap used {nb} blocks of {block_s:g} s (fewer than "
                f"{MIN_BLOCKS} of 1 s); on 7 s synthetic logs such intervals contained the truth "
                f"in 86-98 % of cases, below the nominal 95 % for some parameters"]
    return []


def _check_tau(tau: float | None, tau_ci95: float | None) -> None:
    """EstimationError unless a given τ [s] is finite and > 0 and its half-width finite, ≥ 0."""
    if tau is not None and not (np.isfinite(tau) and tau > 0):
        raise EstimationError(f"actuator time constant must be > 0 s, got {tau}")
    if tau_ci95 is not None and not (np.isfinite(tau_ci95) and tau_ci95 >= 0):
        raise EstimationError(f"actuator time constant interval must be >= 0 s, got {tau_ci95}")


def _stack(ud: list[np.ndarray], i: int, coupled: bool) -> np.ndarray:
    """Design matrix of axis i: own u̇_fa, [ü_fa (yaw)], [others' u̇_fa]."""
    others = [j for j in range(3) if j != i] if coupled else []
    g2col = [ud[3]] if i == 2 else []
    return np.column_stack([ud[i]] + g2col + [ud[j] for j in others])


def _axis_result(ax: str, i: int, fit: LsFit, ci: np.ndarray, tau_i: float, src: str,
                 t: np.ndarray, R: np.ndarray, y: np.ndarray, coupled: bool, max_rel_ci: float,
                 halves: tuple[float, float], where: str) -> AxisEffectiveness:
    name = AXIS_NAMES[i]
    g1, g1ci = float(fit.theta[0]), float(ci[0])
    warn = []
    ident = bool(np.isfinite(g1ci) and g1 > 0 and g1ci <= max_rel_ci * abs(g1))
    if g1 <= 0:
        warn.append(f"{name}: G1 = {g1:.3g} ≤ 0 is sign-implausible; not uploadable")
    elif not ident:
        warn.append(f"{name}: G1 = {g1:.3g} ± {g1ci:.2g} is not identifiable from this log "
                    f"(interval wider than {max_rel_ci:.0%}); not uploadable")
    if fit.r2 < R2_WARN:
        warn.append(f"{name}: poor fit (R² {fit.r2:.2f} < {R2_WARN}); the estimate may be biased")
    # each half has ~√2 the full-log standard error, so their difference ~2x: warn beyond 3σ
    if np.all(np.isfinite(halves)) and abs(halves[0] - halves[1]) > 3.0 * 2.0 * g1ci / 1.96:
        warn.append(f"{name}: G1 of the first and second half of the log disagree "
                    f"({halves[0]:.3g} vs {halves[1]:.3g}, interval ± {g1ci:.2g})")
    g2, g2ci, g2_ok = float("nan"), float("nan"), True
    if ax == "r":
        g2, g2ci = float(fit.theta[1]), float(ci[1])
        if g2 < 0:
            g2_ok = False
            warn.append(f"yaw: G2 = {g2:.3g} < 0 is sign-implausible (spin-up torque opposes "
                        f"the yaw command); not uploadable")
        elif not (np.isfinite(g2ci) and g2ci <= abs(g2)):
            g2_ok = False
            warn.append(f"yaw: G2 = {g2:.3g} ± {g2ci:.2g} is not identifiable; not uploadable")
    off = 1 + (1 if ax == "r" else 0)
    others = [j for j in range(3) if j != i] if coupled else []
    coupling = {AXES[j]: float(fit.theta[off + k]) for k, j in enumerate(others)}
    return AxisEffectiveness(ax, g1, g1ci, g2, g2ci, fit.r2, tau_i, src, fit, t, R, y, coupling,
                             ident, g2_ok, warn, float(fit.ci95[0]), halves)
