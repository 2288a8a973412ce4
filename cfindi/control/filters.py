"""Discrete filters of the INDI loops: second-order low-pass H(z) and actuator model A(z).

H(s) = ωn² / (s² + 2ζωn s + ωn²) (thesis eq 3.5) discretised by Tustin with prewarping at ωn
(eq 3.6): s = ωn/tan(ωn Ts/2) · (1 − z⁻¹)/(1 + z⁻¹). With K = tan(ωn Ts/2) this gives
(eqs 3.7-3.8, corrected, see docs/core-control.md)

    n = [1, 2, 1],  d0 = 1/K² + 2ζ/K + 1,  d1 = 2 − 2/K²,  d2 = 1/K² − 2ζ/K + 1

(the thesis prints d1 = −2/K² + 4ζ/K, which breaks the unit DC gain). Multiplying by K² gives the
firmware's form (``filter.h``, Q = 1/(2ζ)): b0 = K²/P, a1 = 2(K² − 1)/P, a2 = (K² − K/Q + 1)/P,
P = K² + K/Q + 1, K = tan(π Fc Ts).

A(s) = k/(1 + τ s) by zero-order hold (eq 3.4): A(z) = kα/(z + α − 1), α = 1 − exp(−Ts/τ),
i.e. y[n+1] = y[n] + α (k u[n] − y[n]).

The numba kernels work on a 4-float history ``[x1, x2, y1, y2]`` (direct form I, as the
firmware's ``update_second_order_low_pass``) so the filter banks are plain slices of a
controller's flat state array.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from cfindi.errors import ConfigError

#: Coefficient vector layout used by the kernels: [b0, b1, b2, a1, a2] (a0 = 1).
N_COEF = 5
N_HIST = 4  #: history per filtered channel: [x[k-1], x[k-2], y[k-1], y[k-2]]


def _check_positive(**kw: float) -> None:
    for k, v in kw.items():
        if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v > 0):
            raise ConfigError(f"{k} must be a finite positive number, got {v!r}")


def lowpass2_coeffs(wn: float, zeta: float, ts: float) -> np.ndarray:
    """[b0, b1, b2, a1, a2] of H(z) for ωn [rad/s], ζ [-], Ts [s] (Tustin, prewarped at ωn)."""
    _check_positive(wn=wn, zeta=zeta, ts=ts)
    if wn * ts / 2.0 >= math.pi / 2.0:
        raise ConfigError(f"wn={wn} rad/s is above the Nyquist frequency for ts={ts} s")
    k = math.tan(wn * ts / 2.0)
    d0 = 1.0 / k**2 + 2.0 * zeta / k + 1.0
    d1 = 2.0 - 2.0 / k**2
    d2 = 1.0 / k**2 - 2.0 * zeta / k + 1.0
    return np.array([1.0 / d0, 2.0 / d0, 1.0 / d0, d1 / d0, d2 / d0])


def lowpass2_coeffs_thesis_printed(wn: float, zeta: float, ts: float) -> np.ndarray:
    """Eq 3.8 exactly as printed (wrong d1); kept only so tests can show the misprint."""
    k = math.tan(wn * ts / 2.0)
    d0 = 1.0 / k**2 + 2.0 * zeta / k + 1.0
    d1 = -2.0 / k**2 + 4.0 * zeta / k
    d2 = 1.0 / k**2 - 2.0 * zeta / k + 1.0
    return np.array([1.0 / d0, 2.0 / d0, 1.0 / d0, d1 / d0, d2 / d0])


def butterworth2_fw_coeffs(cutoff_hz: float, ts: float, q: float = 0.7071) -> np.ndarray:
    """The firmware's ``init_second_order_low_pass`` (tau = 1/(2π Fc), Q = 0.7071) [b0..a2]."""
    _check_positive(cutoff_hz=cutoff_hz, ts=ts, q=q)
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    k = math.tan(ts / (2.0 * tau))
    poly = k * k + k / q + 1.0
    b0 = k * k / poly
    return np.array([b0, 2.0 * b0, b0, 2.0 * (k * k - 1.0) / poly, (k * k - k / q + 1.0) / poly])


def actuator_alpha(tau: float, ts: float) -> float:
    """ZOH pole parameter α = 1 − exp(−Ts/τ) of A(z) = kα/(z + α − 1)."""
    _check_positive(tau=tau, ts=ts)
    return 1.0 - math.exp(-ts / tau)


def actuator_tf(tau: float, ts: float, k: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A(z) as (num, den) in powers of z⁻¹: (kα z⁻¹)/(1 + (α − 1) z⁻¹)."""
    a = actuator_alpha(tau, ts)
    return np.array([0.0, k * a]), np.array([1.0, a - 1.0])


def lowpass2_tf(coef: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) in powers of z⁻¹ from a [b0, b1, b2, a1, a2] vector (scipy.signal order)."""
    c = np.asarray(coef, dtype=float)
    return c[:3].copy(), np.array([1.0, c[3], c[4]])


@nb.njit(cache=True, fastmath=False, inline="always")
def biquad_step(c: np.ndarray, h: np.ndarray, j: int, x: float) -> float:
    """One DF-I update of the channel whose history is h[j:j+4]; returns y[k]."""
    y = c[0] * x + c[1] * h[j] + c[2] * h[j + 1] - c[3] * h[j + 2] - c[4] * h[j + 3]
    h[j + 1] = h[j]
    h[j] = x
    h[j + 3] = h[j + 2]
    h[j + 2] = y
    return y


@nb.njit(cache=True)
def biquad_reset(h: np.ndarray, j: int, value: float) -> None:
    """Set the history of one channel to a steady state at ``value`` (unit DC gain)."""
    h[j] = value
    h[j + 1] = value
    h[j + 2] = value
    h[j + 3] = value


@nb.njit(cache=True)
def _lfilter_kernel(c: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
    h = np.zeros(N_HIST)
    for i in range(x.shape[1]):
        h[:] = 0.0
        for n in range(x.shape[0]):
            y[n, i] = biquad_step(c, h, 0, x[n, i])


def lowpass2_filter(coef: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Filter a signal along axis 0 (zero initial history) with the numba kernel; any trailing shape."""
    x = np.asarray(x, dtype=np.float64)
    x2 = np.ascontiguousarray(x.reshape(x.shape[0], -1))
    y = np.empty_like(x2)
    _lfilter_kernel(np.asarray(coef, dtype=np.float64), x2, y)
    return y.reshape(x.shape)


def actuator_filter(tau: float, ts: float, u: np.ndarray, y0: float = 0.0) -> np.ndarray:
    """Response y[n] (along axis 0) of A(z) with k = 1 to command u: y[n+1] = y[n] + α(u[n] − y[n])."""
    a = actuator_alpha(tau, ts)
    u = np.asarray(u, dtype=np.float64)
    y = np.empty_like(u)
    yk = np.full(u.shape[1:], y0, dtype=np.float64)
    for n in range(u.shape[0]):
        y[n] = yk
        yk = yk + a * (u[n] - yk)
    return y
