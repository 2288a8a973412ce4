"""Thesis inner loop: INDI on angular acceleration and thrust (eq 2.24) with attitude/rate P (Fig 2-3).

    ω_ref = K_η (η_ref − η)        (yaw error wrapped; clamped to ±max_rate)
    ν_ω̇   = K_ω (ω_ref − ω)        (clamped to ±max_ang_acc; P loops on unfiltered η, ω)
    Ω_c   = Ω_f + (G1 + G2)⁻¹ ( [ν_ω̇ − ω̇_f ; T_c − T_f] + G2 (Ω_c − Ω_f)[k−1] )     (eq 2.24)
    Ω_c  ← clip(Ω_c, Ω_min, Ω_max)

ω̇_f is the backward difference of H(z)·ω; Ω_f = H(z)·Ω_meas when rotor speeds are measured,
else H(z)·A'(z)·Ω_c (Fig 3-6); T_f is the model thrust at Ω_f. The 4x4 G1 (eq 2.21) is the
Jacobian of [I⁻¹ M_P ; T] with respect to the rotor speeds at Ω_f (2 k_F Ω for quadratic
rotors), including the rotor-gyroscopic term; G2 (eq 2.22) = I⁻¹ [0; 0; −I_rzz s_z]/T_s maps the
rotor-speed change per step to the spin-up reaction torque. Signs follow the plant
(cfindi.dynamics; s_z = spin along body +z, −1 for the CCW rotors M1/M3); the thesis' printed
rows use another motor numbering and the opposite rotor-inertia sign (docs/core-control.md).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from cfindi.control.filters import N_HIST, actuator_alpha, biquad_reset, biquad_step, lowpass2_coeffs
from cfindi.control.gains import ThesisGains
from cfindi.control.mathutil import solve4, wrap_pi
from cfindi.params.vehicle import ROTOR_SPIN_Z, ROTOR_X_SIGN, ROTOR_Y_SIGN, VehicleParams

_J = dict(cache=True, fastmath=False)

# ---- parameter vector (pi) -------------------------------------------------------------------
PI_HC = 0  # 5
PI_TS = 5
PI_ALPHA = 6
PI_KETA = 7  # 3
PI_KOM = 10  # 3
PI_MAXRATE = 13
PI_MAXANGACC = 14
PI_MASS = 15
PI_IINV = 16  # 9 row-major
PI_RX = 25  # 4
PI_RY = 29  # 4
PI_SPIN = 33  # 4
PI_KF1, PI_KF2, PI_KM1, PI_KM2 = 37, 38, 39, 40
PI_IR = 41
PI_WMIN, PI_WMAX, PI_WFLOOR = 42, 43, 44
PI_ROTMEAS = 45
PI_GYRO = 46
N_PI = 47

# ---- state vector (si) -----------------------------------------------------------------------
SI_HW = 0  # 3 x 4 gyro filter histories
SI_HOM = 12  # 4 x 4 rotor-speed filter histories
SI_OMA = 28  # 4 actuator-model rotor speeds A'(z) Ω_c [rad/s]
SI_DOM = 32  # 4 previous increment Ω_c − Ω_f [rad/s]
SI_NU = 36  # 3 ν_ω̇ [rad/s²]
SI_WREF = 39  # 3 ω_ref [rad/s]
SI_WDOT = 42  # 3 ω̇_f [rad/s²]
SI_OMC = 45  # 4 Ω_c [rad/s]
SI_TF = 49  # T_f [N]
SI_OMF = 50  # 4 Ω_f [rad/s]
SI_WF = 54  # 3 ω_f [rad/s]
N_SI = 57
N_WK_INNER = 44  #: scratch floats needed by inner_step1


def inner_params(vehicle: VehicleParams, gains: ThesisGains) -> np.ndarray:
    """Packed inner-loop parameters (controller model = ``vehicle``)."""
    ts = 1.0 / gains.inner_rate_hz
    p = np.zeros(N_PI)
    p[PI_HC:PI_HC + 5] = lowpass2_coeffs(gains.filter_wn, gains.filter_zeta, ts)
    p[PI_TS] = ts
    p[PI_ALPHA] = actuator_alpha(vehicle.motor_tau, ts)
    p[PI_KETA:PI_KETA + 3] = gains.k_eta
    p[PI_KOM:PI_KOM + 3] = gains.k_omega
    p[PI_MAXRATE] = gains.max_rate
    p[PI_MAXANGACC] = gains.max_ang_acc
    p[PI_MASS] = vehicle.mass
    p[PI_IINV:PI_IINV + 9] = np.linalg.inv(vehicle.inertia_matrix).ravel()
    p[PI_RX:PI_RX + 4] = np.array(ROTOR_X_SIGN) * vehicle.lever_x
    p[PI_RY:PI_RY + 4] = np.array(ROTOR_Y_SIGN) * vehicle.lever_y
    p[PI_SPIN:PI_SPIN + 4] = ROTOR_SPIN_Z
    p[PI_KF1], p[PI_KF2] = vehicle.thrust_lin, vehicle.thrust_quad
    p[PI_KM1], p[PI_KM2] = vehicle.torque_lin, vehicle.torque_quad
    p[PI_IR] = vehicle.rotor_inertia
    p[PI_WMIN], p[PI_WMAX] = vehicle.omega_min, vehicle.omega_max
    p[PI_WFLOOR] = gains.omega_floor_frac * vehicle.hover_rotor_speed()
    p[PI_ROTMEAS] = 1.0 if gains.rotor_feedback == "measured" else 0.0
    p[PI_GYRO] = 1.0 if vehicle.rotor_gyro else 0.0
    return p


@nb.njit(**_J, inline="always")
def g1g2_kernel(p: np.ndarray, omega: np.ndarray, rates: np.ndarray, G1: np.ndarray,
                G2: np.ndarray) -> None:
    """G1 (4x4, eq 2.21) at rotor speeds ``omega`` and body rates ``rates``; G2 (4x4, eq 2.22)."""
    iinv = p[PI_IINV:PI_IINV + 9]
    ir = p[PI_IR] * p[PI_GYRO]
    ts = p[PI_TS]
    for j in range(4):
        w = omega[j]
        dt = p[PI_KF1] + 2.0 * p[PI_KF2] * w
        dq = p[PI_KM1] + 2.0 * p[PI_KM2] * w
        s = p[PI_SPIN + j]
        # ∂M/∂Ω_j (body FRD): r × (0, 0, −dT), drag reaction −s dQ e_z, gyro −ω × (I_r s e_z)
        mx = -p[PI_RY + j] * dt - rates[1] * ir * s
        my = p[PI_RX + j] * dt + rates[0] * ir * s
        mz = -s * dq
        z2 = -ir * s / ts  # spin-up reaction −I_r s Ω̇ e_z, per rotor-speed step over T_s
        for i in range(3):
            G1[i, j] = iinv[3 * i] * mx + iinv[3 * i + 1] * my + iinv[3 * i + 2] * mz
            G2[i, j] = iinv[3 * i + 2] * z2
        G1[3, j] = dt
        G2[3, j] = 0.0


def g1g2(vehicle: VehicleParams, omega: np.ndarray, rates: np.ndarray | None = None,
         ts: float = 1.0 / 500.0) -> tuple[np.ndarray, np.ndarray]:
    """(G1, G2) of ``vehicle`` at rotor speeds ``omega`` (4,) [rad/s] and body rates (3,) [rad/s]."""
    from dataclasses import replace as _r

    from cfindi.control.gains import ThesisGains as _G

    p = inner_params(vehicle, _r(_G(), inner_rate_hz=1.0 / ts, outer_rate_hz=1.0 / ts))
    G1, G2 = np.zeros((4, 4)), np.zeros((4, 4))
    g1g2_kernel(p, np.asarray(omega, dtype=float), np.zeros(3) if rates is None
                else np.asarray(rates, dtype=float), G1, G2)
    return G1, G2


@nb.njit(**_J, inline="always")
def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


@nb.njit(**_J, inline="always")
def model_thrust(p: np.ndarray, w: np.ndarray) -> float:
    """Collective thrust [N] of the controller's rotor model at rotor speeds w."""
    t = 0.0
    for j in range(4):
        t += p[PI_KF1] * w[j] + p[PI_KF2] * w[j] * w[j]
    return t


@nb.njit(**_J)
def inner_init1(si: np.ndarray, p: np.ndarray, rates: np.ndarray, omega: np.ndarray) -> None:
    """Steady-state inner state at body rates ``rates`` and rotor speeds ``omega``."""
    si[:] = 0.0
    for i in range(3):
        biquad_reset(si, SI_HW + N_HIST * i, rates[i])
        si[SI_WF + i] = rates[i]
    for j in range(4):
        biquad_reset(si, SI_HOM + N_HIST * j, omega[j])
        si[SI_OMA + j] = omega[j]
        si[SI_OMC + j] = omega[j]
        si[SI_OMF + j] = omega[j]
    si[SI_TF] = model_thrust(p, omega)


@nb.njit(**_J, inline="always")
def inner_step1(si: np.ndarray, p: np.ndarray, gyro: np.ndarray, phi: float, theta: float,
                psi: float, rotor: np.ndarray, phic: float, thetac: float, psiref: float,
                tc: float, u: np.ndarray, wk: np.ndarray, G1: np.ndarray, G2: np.ndarray) -> None:
    """One inner-loop step of one vehicle: updates ``si``, writes Ω_c [rad/s] into ``u`` (4,).

    ``wk``: scratch of at least N_WK_INNER floats, G1/G2: (4, 4) scratch (no allocation in the
    hot loop)."""
    c = p[PI_HC:PI_HC + 5]
    ts = p[PI_TS]
    e0 = phic - phi
    e1 = thetac - theta
    e2 = wrap_pi(psiref - psi)
    mr = p[PI_MAXRATE]
    ma = p[PI_MAXANGACC]
    rhs = wk[0:4]
    for i in range(3):
        e = e0 if i == 0 else (e1 if i == 1 else e2)
        wr = _clamp(p[PI_KETA + i] * e, -mr, mr)
        si[SI_WREF + i] = wr
        nu = _clamp(p[PI_KOM + i] * (wr - gyro[i]), -ma, ma)
        si[SI_NU + i] = nu
        j = SI_HW + N_HIST * i
        si[SI_WF + i] = biquad_step(c, si, j, gyro[i])
        si[SI_WDOT + i] = (si[j + 2] - si[j + 3]) / ts
    omf = si[SI_OMF:SI_OMF + 4]
    wlin = wk[4:8]
    for j in range(4):
        src = si[SI_OMA + j]
        if p[PI_ROTMEAS] != 0.0 and math.isfinite(rotor[j]):
            src = rotor[j]
        omf[j] = biquad_step(c, si, SI_HOM + N_HIST * j, src)
        wlin[j] = max(omf[j], p[PI_WFLOOR])
    tf = model_thrust(p, omf)
    si[SI_TF] = tf
    g1g2_kernel(p, wlin, si[SI_WF:SI_WF + 3], G1, G2)
    for i in range(4):
        g2d = 0.0
        for j in range(4):
            g2d += G2[i, j] * si[SI_DOM + j]
            G1[i, j] += G2[i, j]
        if i < 3:
            rhs[i] = si[SI_NU + i] - si[SI_WDOT + i] + g2d
        else:
            rhs[i] = tc - tf + g2d
    dom = wk[40:44]
    dom[:] = 0.0
    ok = solve4(G1, rhs, dom)
    alpha = p[PI_ALPHA]
    for j in range(4):
        d = dom[j] if ok else 0.0
        wc = _clamp(omf[j] + d, p[PI_WMIN], p[PI_WMAX])
        si[SI_OMC + j] = wc
        si[SI_DOM + j] = wc - omf[j]
        si[SI_OMA + j] += alpha * (wc - si[SI_OMA + j])
        u[j] = wc
