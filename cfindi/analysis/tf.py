"""Discrete SISO systems with block-diagram algebra, in state space (on top of ``scipy.signal``).

``Tf(num, den, dt)`` builds (num[0] + num[1] z⁻¹ + ...)/(den[0] + den[1] z⁻¹ + ...). Series
(``a * b``: u -> b -> a), parallel (``a + b``), negation, :meth:`Tf.inv` (systems with a non-zero
feed-through) and :func:`feedback` are done on state-space realisations, which stays accurate
where multiplying polynomials would not: the INDI loops have clustered poles near z = 1 and an
integrator (1 − F)⁻¹ inside the loop, whose polynomial products lose six digits of DC gain.
:meth:`Tf.tf` gives the (non-minimal) polynomial form for display; :meth:`Tf.dlti` a
``scipy.signal.dlti``.
"""
from __future__ import annotations

import warnings

import numpy as np
import scipy.signal as sig


class Tf:
    """x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k] with sample time ``dt`` [s].

    ``Tf(num, den, dt)`` (z⁻¹ coefficients) or ``Tf(A, B, C, D, dt)``.
    """

    __slots__ = ("A", "B", "C", "D", "dt")

    def __init__(self, *args: object) -> None:
        if len(args) == 3:                                   # Tf(num, den, dt) in z⁻¹
            num, den, dt = args
            A, B, C, D = _ss_from_zinv(np.asarray(num, float), np.asarray(den, float))
        elif len(args) == 5:
            A, B, C, D, dt = args
        else:
            raise TypeError("Tf(num, den, dt) or Tf(A, B, C, D, dt)")
        n = np.asarray(A, float).shape[0] if np.size(A) else 0
        self.A = np.asarray(A, float).reshape(n, n)
        self.B = np.asarray(B, float).reshape(n, 1)
        self.C = np.asarray(C, float).reshape(1, n)
        self.D = float(np.asarray(D, float).reshape(-1)[0])
        self.dt = float(dt)

    # --- constructors --------------------------------------------------------------------
    @staticmethod
    def const(k: float, dt: float) -> Tf:
        """Static gain ``k``."""
        return Tf(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), k, dt)

    @staticmethod
    def delay(n: int, dt: float) -> Tf:
        """Pure delay z⁻ⁿ."""
        return Tf(np.r_[np.zeros(n), 1.0], np.array([1.0]), dt) if n else Tf.const(1.0, dt)

    @property
    def order(self) -> int:
        return self.A.shape[0]

    # --- algebra -------------------------------------------------------------------------
    def _coerce(self, other: Tf | float) -> Tf:
        if isinstance(other, Tf):
            if abs(other.dt - self.dt) > 1e-15:
                raise ValueError(f"sample times differ: {self.dt} vs {other.dt}")
            return other
        return Tf.const(float(other), self.dt)

    def __mul__(self, other: Tf | float) -> Tf:
        """Series connection: (self * other)(u) = self(other(u))."""
        b = self._coerce(other)
        a = self
        na, nb = a.order, b.order
        A = np.block([[b.A, np.zeros((nb, na))], [a.B @ b.C, a.A]])
        B = np.vstack([b.B, a.B * b.D])
        C = np.hstack([a.D * b.C, a.C])
        return Tf(A, B, C, a.D * b.D, self.dt)

    def __rmul__(self, other: float) -> Tf:
        return self._coerce(other) * self

    def __add__(self, other: Tf | float) -> Tf:
        b = self._coerce(other)
        a = self
        na, nb = a.order, b.order
        A = np.block([[a.A, np.zeros((na, nb))], [np.zeros((nb, na)), b.A]])
        return Tf(A, np.vstack([a.B, b.B]), np.hstack([a.C, b.C]), a.D + b.D, self.dt)

    __radd__ = __add__

    def __neg__(self) -> Tf:
        return Tf(self.A, self.B, -self.C, -self.D, self.dt)

    def __sub__(self, other: Tf | float) -> Tf:
        return self + (-self._coerce(other))

    def __rsub__(self, other: float) -> Tf:
        return self._coerce(other) - self

    def inv(self) -> Tf:
        """Inverse system (requires a non-zero feed-through D)."""
        if abs(self.D) < 1e-14:
            raise ValueError("cannot invert a strictly proper system")
        di = 1.0 / self.D
        return Tf(self.A - self.B @ self.C * di, self.B * di, -self.C * di, di, self.dt)

    def __truediv__(self, other: Tf | float) -> Tf:
        return self * self._coerce(other).inv()

    # --- analysis ------------------------------------------------------------------------
    def dcgain(self) -> float:
        """Gain at z = 1."""
        if self.order == 0:
            return self.D
        return float((self.C @ np.linalg.solve(np.eye(self.order) - self.A, self.B)).item()
                     + self.D)

    def poles(self) -> np.ndarray:
        """Eigenvalues of A (all modes of this realisation)."""
        return np.linalg.eigvals(self.A) if self.order else np.zeros(0)

    def is_stable(self) -> bool:
        """All modes strictly inside the unit circle."""
        return bool(np.all(np.abs(self.poles()) < 1.0))

    def lsim(self, u: np.ndarray) -> np.ndarray:
        """Response to the sampled input ``u`` from a zero state (same length)."""
        u = np.asarray(u, dtype=float).reshape(-1)
        if self.order == 0:
            return self.D * u
        _, y, _ = sig.dlsim((self.A, self.B, self.C, np.array([[self.D]]), self.dt), u)
        return y.reshape(-1)

    def step(self, n: int) -> np.ndarray:
        """First ``n`` samples of the unit-step response."""
        return self.lsim(np.ones(n))

    def impulse(self, n: int) -> np.ndarray:
        """First ``n`` samples of the unit-impulse response."""
        u = np.zeros(n)
        u[0] = 1.0
        return self.lsim(u)

    def freqresp(self, w: np.ndarray) -> np.ndarray:
        """Complex frequency response at angular frequencies ``w`` [rad/s]."""
        z = np.exp(1j * np.asarray(w, dtype=float) * self.dt)
        eye = np.eye(self.order)
        return np.array([(self.C @ np.linalg.solve(zi * eye - self.A, self.B)).item() + self.D
                         if self.order else self.D for zi in z])

    def tf(self) -> tuple[np.ndarray, np.ndarray]:
        """(num, den) in powers of z⁻¹ of this realisation (not minimal)."""
        if self.order == 0:
            return np.array([self.D]), np.array([1.0])
        num, den = sig.ss2tf(self.A, self.B, self.C, np.array([[self.D]]))
        return num.reshape(-1), den.reshape(-1)

    def dlti(self) -> sig.dlti:
        """``scipy.signal.dlti`` state-space object."""
        return sig.dlti(self.A, self.B, self.C, np.array([[self.D]]), dt=self.dt)


def feedback(G: Tf, Hf: Tf | float, sign: float = -1.0) -> Tf:
    """Closed loop y = G·e, e = u + sign·Hf·y (default negative feedback): G/(1 − sign·Hf·G)."""
    Hf = G._coerce(Hf)
    ng, nh = G.order, Hf.order
    # e = u + s*(Ch xh + Dh y), y = Cg xg + Dg e  ->  solve the algebraic loop
    s = sign
    den = 1.0 - s * Hf.D * G.D
    if abs(den) < 1e-14:
        raise ValueError("algebraic loop is singular")
    # y = (Cg xg + Dg u + Dg s Ch xh) / den ; e = u + s Ch xh + s Dh y
    cy_g = G.C / den
    cy_h = G.D * s * Hf.C / den
    dy = G.D / den
    ce_g = s * Hf.D * cy_g
    ce_h = s * Hf.C + s * Hf.D * cy_h
    de = 1.0 + s * Hf.D * dy
    A = np.block([[G.A + G.B @ ce_g, G.B @ ce_h],
                  [Hf.B @ cy_g, Hf.A + Hf.B @ cy_h]])
    B = np.vstack([G.B * de, Hf.B * dy])
    C = np.hstack([cy_g, cy_h])
    return Tf(A, B, C, dy, G.dt)


def _ss_from_zinv(num: np.ndarray, den: np.ndarray):
    num = np.atleast_1d(num)
    den = np.atleast_1d(den)
    if den.size == 0 or den[0] == 0.0:
        raise ValueError("non-causal or empty denominator (den[0] must be non-zero)")
    n = max(num.size, den.size)
    num = np.pad(num, (0, n - num.size)) / den[0]
    den = np.pad(den, (0, n - den.size)) / den[0]
    if n == 1:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), num[0]
    with warnings.catch_warnings():   # leading numerator zeros (a delay) are fine here
        warnings.simplefilter("ignore", sig.BadCoefficients)
        A, B, C, D = sig.tf2ss(num, den)   # equal-length z-power coefficients == z⁻¹ form
    return A, B, C, D
