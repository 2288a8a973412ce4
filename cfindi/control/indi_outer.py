"""Thesis outer loop: INDI on the linear acceleration (eq 2.35) with position/velocity P (Fig 2-5).

    v_ref = K_ξ (ξ_ref − ξ) + v_ff           (clamped to ±max_vel; MODE_VELOCITY: v_ref = v_ff)
    ν_v̇   = K_v (v_ref − v) + a_ff           (clamped to ±max_acc)
    [Φ̃, Θ̃, T̃] = G⁺(Φf, Θf, Ψf, T0) (ν_v̇ − v̇_f)     G = ∂v̇/∂[Φ, Θ, T]  (eq 2.32, sign fixed)
    Φ_c = Φ_f + Φ̃,  Θ_c = Θ_f + Θ̃             (clamped to ±max_tilt, eq 2.36)
    T_c = T0 + T̃                              (clamped to [thrust_min, thrust_max])

with G⁺ the Moore-Penrose pseudo-inverse and, in the hardware variant of §3.3.4 (Fig 3-9),
T0 = A'(z)·H(z)·T_c (the previous command, filtered by H then passed through the actuator
model, as the firmware). Otherwise T0 is supplied (the thrust of the H-filtered rotor speeds).
v̇ is the kinematic acceleration in NED (≈ 0 at hover): R(q)·f_acc + g e_z. The same H(z)
filters v̇, Φ, Θ, Ψ and (hardware) T_c. G's thrust column is −R e_z/m and its angle columns are
T0/m·∂(−R e_z)/∂(Φ, Θ); the thesis prints −G (see docs/core-control.md, misprint 3).

Usable stand-alone (offboard ground station, any rate): :class:`ThesisOuterLoop`.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from cfindi.control.base import (
    MODE_VELOCITY, N_REF, R_ACC, R_MODE, R_POS, R_VEL, R_YAW, flat2,
)
from cfindi.control.filters import N_HIST, biquad_reset, biquad_step, lowpass2_coeffs, actuator_alpha
from cfindi.control.gains import ThesisGains
from cfindi.control.mathutil import pinv3, wrap_pi

_J = dict(cache=True, fastmath=False)

# ---- stand-alone measurement layout (..., N_OMEAS) -------------------------------------------
O_POS = slice(0, 3)  #: position NED [m]
O_VEL = slice(3, 6)  #: velocity NED [m/s]
O_ACC = slice(6, 9)  #: kinematic acceleration NED [m/s²] (gravity removed, ≈ 0 at hover)
O_EUL = slice(9, 12)  #: roll, pitch, yaw (ZYX, NED) [rad]
N_OMEAS = 12
# ---- output layout (..., N_OOUT) -------------------------------------------------------------
OUT_ROLL, OUT_PITCH, OUT_YAW, OUT_THRUST = 0, 1, 2, 3  #: [rad], [rad], [rad], [N]
OUT_PHI_T, OUT_THETA_T, OUT_T_T, OUT_T0 = 4, 5, 6, 7  #: increments [rad, rad, N], T0 [N]
N_OOUT = 8

# ---- parameter vector (po) -------------------------------------------------------------------
PO_HC = 0  # 5 H(z) coefficients at the outer rate
PO_ALPHA = 5  # A'(z) at the outer rate
PO_KXI = 6  # 3
PO_KV = 9  # 3
PO_MAXTILT = 12
PO_MAXVEL = 13  # 3
PO_MAXACC = 16  # 3
PO_TMIN = 19
PO_TMAX = 20
PO_MASS = 21
PO_G = 22
PO_TFB = 23  # 0: T0 = A'H T_c (hardware), 1: T0 supplied (rotor-speed based)
N_PO = 24

# ---- state vector (so) -----------------------------------------------------------------------
SO_HA = 0  # 3 x 4 histories of v̇ (NED)
SO_HANG = 12  # 3 x 4 histories of Φ, Θ, Ψ(unwrapped)
SO_HT = 24  # 4: history of T_c
SO_TA = 28  # A'(H(T_c)) state [N]
SO_PSIU = 29  # last unwrapped yaw input [rad]
SO_CMD = 30  # 3: Φ_c, Θ_c, T_c (held between updates)
SO_VREF = 33  # 3
SO_AREF = 36  # 3 (ν_v̇)
SO_AF = 39  # 3 (v̇_f)
SO_TIL = 42  # 3: Φ̃, Θ̃, T̃
SO_T0 = 45
SO_ANGF = 46  # 3: Φ_f, Θ_f, Ψ_f
SO_YAWREF = 49
N_SO = 50
N_WK_OUTER = 42  #: scratch floats needed by outer_step1


def outer_params(gains: ThesisGains, mass: float, gravity: float, thrust_max: float) -> np.ndarray:
    """Packed outer-loop parameters; ``thrust_max`` = max collective thrust of the vehicle [N]."""
    ts = 1.0 / gains.outer_rate_hz
    p = np.zeros(N_PO)
    p[PO_HC:PO_HC + 5] = lowpass2_coeffs(gains.filter_wn, gains.filter_zeta, ts)
    # A'(z) models the thrust response (rotor lag); τ of the vehicle model, at the outer rate
    p[PO_KXI:PO_KXI + 3] = gains.k_xi
    p[PO_KV:PO_KV + 3] = gains.k_v
    p[PO_MAXTILT] = gains.max_tilt
    p[PO_MAXVEL:PO_MAXVEL + 3] = gains.max_vel
    p[PO_MAXACC:PO_MAXACC + 3] = gains.max_acc
    p[PO_TMIN] = gains.thrust_min
    p[PO_TMAX] = gains.thrust_max_frac * thrust_max
    p[PO_MASS] = mass
    p[PO_G] = gravity
    p[PO_TFB] = 0.0 if gains.outer_thrust_feedback == "command" else 1.0
    return p


def set_actuator_tau(po: np.ndarray, tau: float, rate_hz: float) -> None:
    """Set A'(z) of the hardware thrust path from the actuator time constant τ [s]."""
    po[PO_ALPHA] = actuator_alpha(tau, 1.0 / rate_hz)


def outer_G(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray, thrust: np.ndarray,
            mass: float) -> np.ndarray:
    """(..., 3, 3) ∂v̇/∂[Φ, Θ, T] of v̇ = g e_z − (T/m) M_OB e_z  [m/s² per rad, rad, N]."""
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    t = np.asarray(thrust, dtype=float) / mass
    G = np.empty(np.broadcast(phi, theta, psi, t).shape + (3, 3))
    G[..., 0, 0] = t * (cp * st * sf - sp * cf)
    G[..., 1, 0] = t * (sp * st * sf + cp * cf)
    G[..., 2, 0] = t * (ct * sf)
    G[..., 0, 1] = -t * (cp * ct * cf)
    G[..., 1, 1] = -t * (sp * ct * cf)
    G[..., 2, 1] = t * (st * cf)
    G[..., 0, 2] = -(cp * st * cf + sp * sf) / mass
    G[..., 1, 2] = -(sp * st * cf - cp * sf) / mass
    G[..., 2, 2] = -(ct * cf) / mass
    return G


@nb.njit(**_J, inline="always")
def _outer_G1(phi: float, theta: float, psi: float, T0: float, m: float, G: np.ndarray) -> None:
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    t = T0 / m
    G[0, 0] = t * (cp * st * sf - sp * cf)
    G[1, 0] = t * (sp * st * sf + cp * cf)
    G[2, 0] = t * (ct * sf)
    G[0, 1] = -t * (cp * ct * cf)
    G[1, 1] = -t * (sp * ct * cf)
    G[2, 1] = t * (st * cf)
    G[0, 2] = -(cp * st * cf + sp * sf) / m
    G[1, 2] = -(sp * st * cf - cp * sf) / m
    G[2, 2] = -(ct * cf) / m


@nb.njit(**_J, inline="always")
def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


@nb.njit(**_J)
def outer_init1(so: np.ndarray, phi: float, theta: float, psi: float, thrust: float) -> None:
    """Steady-state initial outer state (at rest, attitude Φ, Θ, Ψ, thrust [N])."""
    so[:] = 0.0
    biquad_reset(so, SO_HANG, phi)
    biquad_reset(so, SO_HANG + N_HIST, theta)
    biquad_reset(so, SO_HANG + 2 * N_HIST, psi)
    biquad_reset(so, SO_HT, thrust)
    so[SO_TA] = thrust
    so[SO_PSIU] = psi
    so[SO_CMD] = phi
    so[SO_CMD + 1] = theta
    so[SO_CMD + 2] = thrust
    so[SO_T0] = thrust
    so[SO_ANGF] = phi
    so[SO_ANGF + 1] = theta
    so[SO_ANGF + 2] = psi
    so[SO_YAWREF] = psi


@nb.njit(**_J, inline="always")
def outer_step1(so: np.ndarray, po: np.ndarray, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                phi: float, theta: float, psi: float, ref: np.ndarray, t0_ext: float,
                wk: np.ndarray, G: np.ndarray, Gp: np.ndarray) -> None:
    """One outer-loop step of one vehicle; updates ``so`` (commands in so[SO_CMD:SO_CMD+3]).

    ``wk``: scratch of at least N_WK_OUTER floats; G, Gp: (3, 3) scratch."""
    c = po[PO_HC:PO_HC + 5]
    vel_mode = ref[R_MODE] == MODE_VELOCITY
    for i in range(3):
        if vel_mode:
            vr = ref[R_VEL.start + i]
        else:
            vr = po[PO_KXI + i] * (ref[R_POS.start + i] - pos[i]) + ref[R_VEL.start + i]
        vm = po[PO_MAXVEL + i]
        vr = _clamp(vr, -vm, vm)
        so[SO_VREF + i] = vr
        ar = po[PO_KV + i] * (vr - vel[i]) + ref[R_ACC.start + i]
        am = po[PO_MAXACC + i]
        so[SO_AREF + i] = _clamp(ar, -am, am)
        so[SO_AF + i] = biquad_step(c, so, SO_HA + N_HIST * i, acc[i])
    # filtered attitude (yaw unwrapped before filtering)
    psiu = so[SO_PSIU] + wrap_pi(psi - so[SO_PSIU])
    so[SO_PSIU] = psiu
    phf = biquad_step(c, so, SO_HANG, phi)
    thf = biquad_step(c, so, SO_HANG + N_HIST, theta)
    psf = biquad_step(c, so, SO_HANG + 2 * N_HIST, psiu)
    so[SO_ANGF] = phf
    so[SO_ANGF + 1] = thf
    so[SO_ANGF + 2] = wrap_pi(psf)
    # T0: hardware variant (H then A' on the previous command) or supplied
    tf = biquad_step(c, so, SO_HT, so[SO_CMD + 2])
    so[SO_TA] = so[SO_TA] + po[PO_ALPHA] * (tf - so[SO_TA])
    t0 = so[SO_TA] if po[PO_TFB] == 0.0 else t0_ext
    so[SO_T0] = t0
    _outer_G1(phf, thf, psf, t0, po[PO_MASS], G)
    pinv3(G, Gp, 1e-7, wk[18:42])
    e0 = so[SO_AREF] - so[SO_AF]
    e1 = so[SO_AREF + 1] - so[SO_AF + 1]
    e2 = so[SO_AREF + 2] - so[SO_AF + 2]
    for i in range(3):
        so[SO_TIL + i] = Gp[i, 0] * e0 + Gp[i, 1] * e1 + Gp[i, 2] * e2
    mt = po[PO_MAXTILT]
    so[SO_CMD] = _clamp(phf + so[SO_TIL], -mt, mt)
    so[SO_CMD + 1] = _clamp(thf + so[SO_TIL + 1], -mt, mt)
    so[SO_CMD + 2] = _clamp(t0 + so[SO_TIL + 2], po[PO_TMIN], po[PO_TMAX])
    so[SO_YAWREF] = ref[R_YAW]


@nb.njit(**_J)
def _outer_batch(S: np.ndarray, po: np.ndarray, M: np.ndarray, R: np.ndarray,
                 t0: np.ndarray, out: np.ndarray) -> None:
    n = S.shape[0]
    nr = R.shape[0]
    wk = np.empty(N_WK_OUTER)
    G = np.empty((3, 3))
    Gp = np.empty((3, 3))
    for k in range(n):
        s = S[k]
        m = M[k]
        r = R[k if nr > 1 else 0]
        outer_step1(s, po, m[0:3], m[3:6], m[6:9], m[9], m[10], m[11], r,
                    t0[k if t0.shape[0] > 1 else 0], wk, G, Gp)
        o = out[k]
        o[OUT_ROLL] = s[SO_CMD]
        o[OUT_PITCH] = s[SO_CMD + 1]
        o[OUT_YAW] = s[SO_YAWREF]
        o[OUT_THRUST] = s[SO_CMD + 2]
        o[OUT_PHI_T] = s[SO_TIL]
        o[OUT_THETA_T] = s[SO_TIL + 1]
        o[OUT_T_T] = s[SO_TIL + 2]
        o[OUT_T0] = s[SO_T0]


class ThesisOuterLoop:
    """Stand-alone outer loop (e.g. offboard at 100 Hz): NED measurements -> attitude + thrust [N].

    ``meas`` (..., 12): pos, vel, kinematic acceleration (NED, gravity removed), Euler (Φ, Θ, Ψ);
    ``ref`` (..., N_REF) as :mod:`cfindi.control.base` (MODE_POSITION or MODE_VELOCITY);
    returns (state, out (..., 8)) with out = [Φ_c, Θ_c, Ψ_ref, T_c, Φ̃, Θ̃, T̃, T0].
    Call at ``gains.outer_rate_hz``.
    """

    name = "thesis-outer"

    def __init__(self, gains: ThesisGains, mass: float, thrust_max: float, actuator_tau: float,
                 gravity: float = 9.81) -> None:
        self.gains = gains
        self.rate_hz = gains.outer_rate_hz
        self.mass, self.gravity = float(mass), float(gravity)
        self.params = outer_params(gains, mass, gravity, thrust_max)
        set_actuator_tau(self.params, actuator_tau, self.rate_hz)
        self.n_state = N_SO

    def init(self, batch_shape: tuple[int, ...] = (), euler: np.ndarray | None = None,
             thrust: float | None = None) -> np.ndarray:
        """Initial state at rest (hover thrust m g unless given; attitude 0 unless given)."""
        S = np.zeros(tuple(batch_shape) + (N_SO,))
        flat = S.reshape(-1, N_SO)
        eul = np.zeros(3) if euler is None else np.broadcast_to(euler, tuple(batch_shape) + (3,))
        eul = np.asarray(eul, dtype=float).reshape(-1, 3)
        t = self.mass * self.gravity if thrust is None else float(thrust)
        for k in range(flat.shape[0]):
            e = eul[k if eul.shape[0] > 1 else 0]
            outer_init1(flat[k], e[0], e[1], e[2], t)
        return S

    def step(self, state: np.ndarray, meas: np.ndarray, ref: np.ndarray,
             thrust0: np.ndarray | float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Pure step; ``thrust0`` [N] is used only with outer_thrust_feedback = 'rotor'."""
        new = np.array(state, dtype=np.float64, copy=True)
        out = np.empty(new.shape[:-1] + (N_OOUT,))
        self.step_inplace(new, meas, ref, out, thrust0)
        return new, out

    def step_inplace(self, state: np.ndarray, meas: np.ndarray, ref: np.ndarray, out: np.ndarray,
                     thrust0: np.ndarray | float | None = None) -> None:
        """In-place step on C-contiguous float64 arrays (state and out are overwritten)."""
        S = state.reshape(-1, N_SO)
        M = flat2(meas, N_OMEAS)
        if M.shape[0] != S.shape[0]:
            M = np.ascontiguousarray(np.broadcast_to(M, (S.shape[0], N_OMEAS)))
        R = flat2(ref, N_REF)
        t0 = np.atleast_1d(np.asarray(0.0 if thrust0 is None else thrust0, dtype=np.float64)).ravel()
        _outer_batch(S, self.params, M, R, t0, out.reshape(-1, N_OOUT))
