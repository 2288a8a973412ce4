"""Ordinary least squares with honest uncertainty for filtered, differentiated signals.

The regressors and residuals of the estimators are low-pass filtered and differentiated, so
neighbouring samples are strongly correlated and the textbook covariance σ²(XᵀX)⁻¹ is far too
optimistic. The standard errors here are Newey-West (Bartlett-kernel HAC) with a lag window
covering the filter's correlation length.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cfindi.errors import EstimationError

Z95 = 1.959963984540054  #: two-sided 95 % normal quantile


@dataclass(frozen=True)
class LsFit:
    """Result of y ≈ X·θ: estimates, HAC standard errors, 95 % half-widths, R², residuals."""

    theta: np.ndarray
    se: np.ndarray
    ci95: np.ndarray
    r2: float
    residual: np.ndarray
    fitted: np.ndarray
    n: int
    lags: int

    @property
    def rel_ci95(self) -> np.ndarray:
        """95 % half-width relative to |θ| (inf where θ = 0)."""
        with np.errstate(divide="ignore"):
            return np.abs(self.ci95 / self.theta)


def _bartlett_meat(g: np.ndarray, lags: int) -> np.ndarray:
    """Newey-West "meat" of the sandwich: the long-run covariance of the score rows ``g``
    (n x k) with Bartlett weights up to ``lags`` (clipped to n - 1)."""
    S = g.T @ g
    L = int(max(0, min(lags, g.shape[0] - 1)))
    for lag in range(1, L + 1):
        w = 1.0 - lag / (L + 1.0)
        G = g[lag:].T @ g[:-lag]
        S += w * (G + G.T)
    return S

def ols_hac(X: np.ndarray, y: np.ndarray, lags: int) -> LsFit:
    """Fit y = X θ by least squares; Newey-West covariance with ``lags`` Bartlett lags."""
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float).reshape(-1)
    if X.ndim == 1:
        X = X[:, None]
    n, k = X.shape
    if n <= 4 * k:
        raise EstimationError(f"too few samples for least squares ({n} for {k} parameters)")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(y))):
        raise EstimationError("non-finite values in the regression data")
    scale = np.sqrt(np.sum(X * X, axis=0))
    if np.any(scale == 0.0):
        raise EstimationError("a regressor is identically zero (no excitation)")
    Xs = X / scale
    theta_s, *_ = np.linalg.lstsq(Xs, y, rcond=None)
    fitted = Xs @ theta_s
    res = y - fitted
    XtX_inv = np.linalg.inv(Xs.T @ Xs)
    S = _bartlett_meat(Xs * res[:, None], lags)
    cov = XtX_inv @ S @ XtX_inv
    se = np.sqrt(np.maximum(np.diag(cov), 0.0)) / scale
    theta = theta_s / scale
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res ** 2)) / ss_tot if ss_tot > 0 else float("nan")
    return LsFit(theta, se, Z95 * se, r2, res, fitted, n, int(max(0, min(lags, n - 1))))


def iv_hac(X: np.ndarray, Z: np.ndarray, y: np.ndarray, lags: int) -> LsFit:
    """Instrumental-variable fit of y = X θ with instruments Z (same shape as X, just
    identified): θ = (ZᵀX)⁻¹Zᵀy, Newey-West covariance (ZᵀX)⁻¹ S (XᵀZ)⁻¹, S from Z·residual.
    For regressors measured with noise (errors in variables), where OLS is attenuated."""
    X = np.asarray(X, dtype=float)
    Z = np.asarray(Z, dtype=float)
    y = np.asarray(y, dtype=float).reshape(-1)
    if X.ndim == 1:
        X, Z = X[:, None], Z[:, None]
    n, k = X.shape
    if Z.shape != X.shape:
        raise EstimationError(f"instruments {Z.shape} must match the regressors {X.shape}")
    if n <= 4 * k:
        raise EstimationError(f"too few samples for least squares ({n} for {k} parameters)")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(Z)) and np.all(np.isfinite(y))):
        raise EstimationError("non-finite values in the regression data")
    scale = np.sqrt(np.sum(X * X, axis=0))
    zscale = np.sqrt(np.sum(Z * Z, axis=0))
    if np.any(scale == 0.0) or np.any(zscale == 0.0):
        raise EstimationError("a regressor or instrument is identically zero (no excitation)")
    Xs, Zs = X / scale, Z / zscale
    A = Zs.T @ Xs
    theta_s = np.linalg.solve(A, Zs.T @ y)
    fitted = Xs @ theta_s
    res = y - fitted
    A_inv = np.linalg.inv(A)
    S = _bartlett_meat(Zs * res[:, None], lags)
    cov = A_inv @ S @ A_inv.T
    se = np.sqrt(np.maximum(np.diag(cov), 0.0)) / scale
    theta = theta_s / scale
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(res ** 2)) / ss_tot if ss_tot > 0 else float("nan")
    return LsFit(theta, se, Z95 * se, r2, res, fitted, n, int(max(0, min(lags, n - 1))))
