"""Closed-loop transfer functions of the INDI loops, derived for the loops as implemented.

One INDI axis (inner: ν -> ω̇ with the gyro; outer vertical: v̇_ref -> v̇ with the accelerometer)
is, per controller sample k (all signals in "model acceleration" units, i.e. the command scaled by
the *modelled* effectiveness):

    plant        y = K·P(z)·u + d          K = true / modelled effectiveness, d = the acceleration
                                           the disturbance causes while the command is unchanged
    measurement  y_m = M(z)·y              sensor dynamics/delay (M = z⁻¹ for ω̇ by backward
                                           difference of the sampled rate, M = 1 for an
                                           accelerometer sampled with the state)
    controller   u = F(z)·u + ν − H(z)·y_m F = the fed-back actuator-state model, e.g. H·A'

Eliminating u:  u·(1 − F + K·H·M·P) = ν − H·M·d, hence

    y = [K·P·ν + (1 − F)·d] / D,        D = 1 − F + K·H·M·P.

With a synchronised model F = H·M·P (the same filter on both fed-back paths and an exact
actuator model A' = P) this is D = 1 + (K − 1)·H·M·P, and for K = 1: y = P·ν + (1 − H·M·P)·d.
With P = A and M = z⁻¹ that is Smeur's Ω̇ = A·ν + (1 − z⁻¹AH)·d and Volodscoi's
P = 1 + (K − 1)z⁻¹AH. The seed's Eq 4.1 denominator 1 + (K − z⁻¹)AH does **not** reduce to
A(z) for K = 1 (it is the loop with the measurement path undelayed but the model path delayed);
:func:`seed_eq41` keeps it only for comparison. DC gains: ν -> y is 1 and d -> y is 0 for any K.

Units of d: with an extra mass m_r on a vehicle of mass m, the vertical acceleration the
unchanged thrust produces changes by d = m_r·g/(m + m_r) = K·m_r·g/m (down), with
K = m/(m + m_r) times the thrust-map mismatch. The thesis' d = m_r·g/m_cf (entering after K)
overstates it by 1/K.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cfindi.analysis.tf import Tf, feedback
from cfindi.control.filters import actuator_alpha, butterworth2_fw_coeffs, lowpass2_coeffs


@dataclass(frozen=True)
class LoopTfs:
    """Closed-loop transfer functions of one INDI axis: ``ref`` (ν -> y) and ``dist`` (d -> y)."""

    ref: Tf
    dist: Tf

    def response(self, nu: np.ndarray, d: np.ndarray) -> np.ndarray:
        """y for sampled inputs ν and d (same length, zero initial state = deviations)."""
        return self.ref.lsim(nu) + self.dist.lsim(d)


def first_order(alpha: float, dt: float, gain: float = 1.0) -> Tf:
    """A(z) = k·α z⁻¹/(1 − (1 − α) z⁻¹) (ZOH of k/(τs + 1), α = 1 − exp(−Ts/τ))."""
    return Tf(np.array([0.0, gain * alpha]), np.array([1.0, alpha - 1.0]), dt)


def lowpass(coef: np.ndarray, dt: float) -> Tf:
    """H(z) from a [b0, b1, b2, a1, a2] vector (cfindi.control.filters layout)."""
    c = np.asarray(coef, dtype=float)
    return Tf(c[:3], np.array([1.0, c[3], c[4]]), dt)


def indi_loop(P: Tf, H: Tf, F: Tf, K: float = 1.0, M: Tf | None = None) -> LoopTfs:
    """Closed loop of one INDI axis (see module docstring): y = [K P ν + (1 − F) d]/D."""
    M = M if M is not None else Tf.const(1.0, P.dt)
    # realised as feedback loops: (1 − F)⁻¹ is the INDI integrator, closed through H·M.
    forward = K * P * (1.0 - F).inv()
    return LoopTfs(ref=feedback(forward, H * M),
                   dist=feedback(Tf.const(1.0, P.dt), forward * H * M))


def seed_eq41(A: Tf, H: Tf, K: float = 1.0) -> LoopTfs:
    """The seed's Eq 4.1 as printed: denominator 1 + (K − z⁻¹)·A·H (for comparison only)."""
    z1 = Tf.delay(1, A.dt)
    Dinv = feedback(Tf.const(1.0, A.dt), (K - z1) * A * H)
    return LoopTfs(ref=K * A * Dinv, dist=(1.0 - z1 * A * H) * Dinv)


def volodscoi_eq41(A: Tf, H: Tf, K: float = 1.0) -> LoopTfs:
    """Eq 4.1 with the corrected denominator P = 1 + (K − 1)·z⁻¹·A·H."""
    z1 = Tf.delay(1, A.dt)
    Dinv = feedback(Tf.const(1.0, A.dt), (K - 1.0) * z1 * A * H)
    return LoopTfs(ref=K * A * Dinv, dist=(1.0 - z1 * A * H) * Dinv)


@dataclass(frozen=True)
class AxisModel:
    """Numbers that define one implemented INDI axis.

    ``tau_true`` [s] plant actuator time constant; ``alpha_model`` the controller's actuator-model
    α (firmware ``act_dyn_*``); ``filt_hz`` the controller filter cutoff [Hz] (firmware Butterworth,
    Q = 0.7071) or ``wn``/``zeta`` for the thesis filter; ``K`` effectiveness ratio true/model;
    ``meas_delay`` extra whole samples in the measurement path; ``model_delay`` extra samples in the
    fed-back actuator model (0 when the model is propagated with the same command as the plant).
    """

    rate_hz: float = 500.0
    tau_true: float = 0.0625
    alpha_model: float = 0.03149
    filt_hz: float | None = 8.0
    wn: float | None = None
    zeta: float = 0.7071
    K: float = 1.0
    meas_delay: int = 0
    model_delay: int = 0

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz

    def H(self) -> Tf:
        """Controller filter H(z)."""
        if self.wn is not None:
            return lowpass(lowpass2_coeffs(self.wn, self.zeta, self.dt), self.dt)
        return lowpass(butterworth2_fw_coeffs(float(self.filt_hz), self.dt), self.dt)

    def P(self) -> Tf:
        """True actuator at the controller rate (ZOH of the plant's first-order lag)."""
        return first_order(actuator_alpha(self.tau_true, self.dt), self.dt)

    def A_model(self) -> Tf:
        """The controller's actuator model A'(z)."""
        return first_order(self.alpha_model, self.dt)

    def filter_measurement(self, x: np.ndarray) -> np.ndarray:
        """H·M applied to a sampled signal (started at steady state at x[0])."""
        from cfindi.control.filters import lowpass2_filter

        x = np.asarray(x, dtype=float)
        c = (butterworth2_fw_coeffs(float(self.filt_hz), self.dt) if self.wn is None else
             lowpass2_coeffs(self.wn, self.zeta, self.dt))
        xd = np.concatenate([np.full(self.meas_delay, x[0]), x])[: x.size]
        return lowpass2_filter(c, xd - x[0]) + x[0]

    def loop(self) -> LoopTfs:
        """Closed loop of this axis as implemented."""
        dt = self.dt
        F = self.H() * self.A_model() * Tf.delay(self.model_delay, dt)
        M = Tf.delay(self.meas_delay, dt)
        return indi_loop(self.P(), self.H(), F, self.K, M)


def close_velocity_loop(loop: LoopTfs, k_v: float, k_p: float = 0.0) -> Tf:
    """d -> y with the outer P loops closed: ν = k_v·(k_p·(p_ref − p) − v) + ..., refs held at 0.

    v and p are the trapezoidal integrals of y (I = Ts/2·(1 + z⁻¹)/(1 − z⁻¹)). Returns the
    transfer function from the disturbance d to y.
    """
    dt = loop.ref.dt
    integ = Tf(np.array([dt / 2.0, dt / 2.0]), np.array([1.0, -1.0]), dt)
    outer = k_v * (1.0 + k_p * integ) * integ
    return feedback(Tf.const(1.0, dt), loop.ref * outer) * loop.dist


def recovery_time(t: np.ndarray, err: np.ndarray, t0: float, band: float) -> float:
    """Time after ``t0`` [s] until |err| stays below ``band`` (NaN if it never does)."""
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(err, dtype=float))
    after = t >= t0
    if not np.any(after):
        return float("nan")
    ta, ea = t[after], e[after]
    out = np.flatnonzero(ea >= band)
    if out.size == 0:
        return 0.0
    if out[-1] == ea.size - 1:
        return float("nan")
    return float(ta[out[-1] + 1] - t0)


def simulate_axis(model: AxisModel, nu: np.ndarray, d: np.ndarray,
                  K: np.ndarray | float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Run the axis' difference equations sample by sample (same loop as :meth:`AxisModel.loop`,
    but ``K`` may vary with time, e.g. while a mass is attached). Returns (y, y_f): the output
    and the controller's filtered measurement H·M·y. Inputs are deviations from the initial
    equilibrium (zero state)."""
    from cfindi.control.filters import biquad_step

    nu = np.asarray(nu, dtype=float)
    d = np.asarray(d, dtype=float)
    n = nu.size
    Kt = np.broadcast_to(np.asarray(model.K if K is None else K, dtype=float), (n,))
    c = (butterworth2_fw_coeffs(float(model.filt_hz), model.dt) if model.wn is None else
         lowpass2_coeffs(model.wn, model.zeta, model.dt))
    a_true = actuator_alpha(model.tau_true, model.dt)
    a_m = model.alpha_model
    hist = np.zeros(8)
    ybuf = np.zeros(model.meas_delay + 1)
    mbuf = np.zeros(model.model_delay + 1)
    act = act_m = 0.0
    y = np.empty(n)
    yf = np.empty(n)
    for k in range(n):
        y[k] = Kt[k] * act + d[k]
        ybuf = np.roll(ybuf, 1)
        ybuf[0] = y[k]
        mbuf = np.roll(mbuf, 1)
        mbuf[0] = act_m
        yf[k] = biquad_step(c, hist, 0, ybuf[-1])
        uf = biquad_step(c, hist, 4, mbuf[-1])
        u = uf + nu[k] - yf[k]
        act += a_true * (u - act)
        act_m += a_m * (u - act_m)
    return y, yf
