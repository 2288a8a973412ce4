"""Block bootstrap over the whole regression pipeline, including the actuator τ.

The estimators' regressors are filtered, differentiated signals and their residuals are
coloured; τ (actuator model) is itself an estimate that G1 depends on almost proportionally. The
intervals here therefore come from a bootstrap that

* resamples contiguous *blocks* of rows (default 1 s, never crossing a log segment) with
  replacement, so the residual correlation inside a block is kept;
* redraws τ from its own uncertainty: the regressors are built for ``J`` quantiles of
  N(τ̂, σ_τ²) and every bootstrap replicate picks one of them at random.

Per block the normal-equation sums XᵀX and Xᵀy are precomputed, so a replicate costs one small
solve (least squares, or instrumental variables with the instruments' block sums ZᵀX, Zᵀy).
The 95 % half-width is t(0.975, n_blocks − 1) · the replicates' standard deviation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

#: number of τ quantiles the regressors are built for when τ is uncertain
TAU_QUANTILES = 9


def tau_grid(tau: float, tau_se: float | None, j: int = TAU_QUANTILES) -> np.ndarray:
    """τ values [s] at the quantiles (k + 0.5)/j of N(τ, τ_se²) (just ``[tau]`` if no se)."""
    if not tau_se or not np.isfinite(tau_se) or tau_se <= 0:
        return np.array([float(tau)])
    z = stats.norm.ppf((np.arange(j) + 0.5) / j)
    return np.maximum(float(tau) + z * float(tau_se), 0.2 * float(tau))


def block_ids(t: np.ndarray, seg: np.ndarray, block_s: float) -> np.ndarray:
    """Integer block index per row: rows of one segment within ``block_s`` [s] windows."""
    t = np.asarray(t, dtype=float)
    seg = np.asarray(seg, dtype=int)
    out = np.empty(t.shape, dtype=np.int64)
    base = 0
    for s in np.unique(seg):
        m = seg == s
        k = np.floor((t[m] - t[m][0]) / block_s).astype(np.int64)
        # a short tail block is merged into the previous one
        if k.size and k.max() > 0 and np.sum(k == k.max()) < 0.5 * np.sum(k == 0):
            k[k == k.max()] = k.max() - 1
        out[m] = base + k
        base += int(k.max()) + 1 if k.size else 0
    return out


@dataclass
class BootstrapResult:
    """Replicates (B, k), their mean and 95 % half-widths, and the number of blocks used."""

    draws: np.ndarray
    ci95: np.ndarray
    n_blocks: int

    @property
    def se(self) -> np.ndarray:
        return np.std(self.draws, axis=0, ddof=1)


def block_bootstrap(regs: list[np.ndarray], y: np.ndarray, blocks: np.ndarray, *,
                    n_boot: int = 200, seed: int = 0,
                    instruments: list[np.ndarray] | None = None,
                    gains: np.ndarray | None = None) -> BootstrapResult:
    """Bootstrap y ≈ R·θ over blocks; ``regs`` holds one (n, k) regressor matrix per τ value.

    ``instruments`` (one (n, k) matrix per τ value, as ``regs``): an instrumental-variable fit,
    θ = (ZᵀR)⁻¹Zᵀy per replicate, instead of least squares. ``gains`` (one per τ value): the
    replicate drawn with τ value j is multiplied by gains[j] (a unit scale that depends on τ)."""
    y = np.asarray(y, dtype=float)
    ub, inv = np.unique(blocks, return_inverse=True)
    nb = ub.size
    if nb < 4:
        raise ValueError(f"too few blocks ({nb}) for a block bootstrap")
    k = regs[0].shape[1]
    scale = np.sqrt(np.sum(regs[len(regs) // 2] ** 2, axis=0))
    scale[scale == 0] = 1.0
    A = np.zeros((len(regs), nb, k, k))
    b = np.zeros((len(regs), nb, k))
    order = np.argsort(inv, kind="stable")
    bounds = np.r_[np.flatnonzero(np.r_[True, np.diff(inv[order]) != 0]), order.size]
    ys = y[order]
    for j, R in enumerate(regs):
        Rs = (R / scale)[order]
        Zs = Rs if instruments is None else (instruments[j] / scale)[order]
        for q_, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:])):   # per block: ZᵀR, Zᵀy
            A[j, q_] = Zs[lo:hi].T @ Rs[lo:hi]
            b[j, q_] = Zs[lo:hi].T @ ys[lo:hi]
    g = np.ones(len(regs)) if gains is None else np.asarray(gains, dtype=float)
    rng = np.random.default_rng(seed)
    js = np.empty(n_boot, dtype=np.int64)
    picks = np.empty((n_boot, nb))
    for i in range(n_boot):        # the draws in the order they always had (reproducible)
        js[i] = int(rng.integers(len(regs)))
        picks[i] = np.bincount(rng.integers(nb, size=nb), minlength=nb)
    draws = np.full((n_boot, k), np.nan)
    for j in np.unique(js):        # all replicates of one τ value: one batched solve
        sel = js == j
        AA = np.tensordot(picks[sel], A[j], axes=1)
        bb = picks[sel] @ b[j]
        ok = np.linalg.cond(AA) < 1e12
        if ok.any():
            idx = np.flatnonzero(sel)[ok]
            draws[idx] = g[j] * np.linalg.solve(AA[ok], bb[ok][..., None])[..., 0] / scale
    draws = draws[np.all(np.isfinite(draws), axis=1)]
    q = stats.t.ppf(0.975, nb - 1)
    return BootstrapResult(draws, q * np.std(draws, axis=0, ddof=1), nb)
