"""numba kernel of the firmware-form INDI (``controllerINDI`` + ``positionControllerINDI`` + power).

One call = one 1 kHz stabilizer tick of one vehicle, in the firmware's units (see
:mod:`cfindi.fw.indi_layout`). Follows firmware-indi.md §1.2 (inner), §2.1 (outer), §4.2-4.3
(output chain) step by step; the comments number the steps as there. float64 arithmetic (the
firmware uses float32: results agree to ~1e-6 relative, not bit for bit).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from cfindi.control.filters import N_HIST, biquad_step
from cfindi.fw import names as N
from cfindi.fw import power
from cfindi.fw.indi_layout import (
    FI_ACC, FI_ATT, FI_GYRO, FI_POS, FI_VBAT, FI_VEL, FS_ACCERR, FS_ACCF, FS_ACCFT, FS_ACCREF,
    FS_ACCS, FS_ACTTHRUST, FS_ANG_H, FS_ANGF, FS_ANGS, FS_ATTDES, FS_BODY, FS_CMDPHI, FS_CMDTHETA,
    FS_COEF_OUT, FS_COEF_PQ, FS_COEF_R, FS_CTRL, FS_DDXI_H, FS_DU, FS_MREQ, FS_NU, FS_PHIT,
    FS_PID, FS_POSREF, FS_WK, FS_POSS, FS_PWM, FS_RATE_H, FS_RATED, FS_RATEDES, FS_REFOUT, FS_STEP,
    FS_THETAT, FS_THR_H, FS_THRUST, FS_TINC, FS_TINNER, FS_TINNERF, FS_TT, FS_U_H, FS_UACT,
    FS_UIN, FS_VBATF, FS_VELREF, FS_VELS, FSP_ATT, FSP_MODE, FSP_POS, FSP_RATE, FSP_THRUST,
    FSP_VEL,
)
from cfindi.fw.pid import (
    N_PIDP, N_POSPID_STATE, cap_angle, pos_pid_reset_kernel, pos_pid_step_kernel,
)

#: error_model="numpy": a division by zero gives ±inf/NaN as the firmware's float32 code does
#: (a poisoned ``g1_p = 0``, ``g1_r + g2 = 0``, a singular outer-loop matrix, ``filt_cutoff = 0``)
#: instead of numba's default ZeroDivisionError, which would abort the whole 1 kHz step.
_J = dict(cache=True, fastmath=False, error_model="numpy")

# parameter vector indices (order of names.INDI_PARAM_NAMES, checked in cfindi.fw.indi)
IP_THR_THRESHOLD, IP_BOUND, IP_G1P, IP_G1Q, IP_G1R, IP_G2 = 0, 1, 2, 3, 4, 5
IP_ERR, IP_RATE, IP_ACT = 6, 9, 12
IP_FILT, IP_FILT_R, IP_OUTER = 15, 16, 17
IP_KXI, IP_KDXI, IP_PQCLAMP = 18, 21, 24
N_IP = 25
N_PRM = N_IP + N_PIDP  # INDI params followed by the PID position-controller params

_DT_ATT = 1.0 / N.ATTITUDE_RATE
_G = N.GRAVITY_FW
_DEG = math.pi / 180.0


@nb.njit(**_J, inline="always")
def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


@nb.njit(**_J)
def fw_filter_coeffs(cutoff_hz: float, ts: float, out: np.ndarray) -> None:
    """init_second_order_low_pass(tau = 1/(2π Fc), Q = 0.7071) -> [b0, b1, b2, a1, a2]."""
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    k = math.tan(ts / (2.0 * tau))
    q = N.BUTTERWORTH_Q
    poly = k * k + k / q + 1.0
    out[0] = k * k / poly
    out[1] = 2.0 * out[0]
    out[2] = out[0]
    out[3] = 2.0 * (k * k - 1.0) / poly
    out[4] = (k * k - k / q + 1.0) / poly


@nb.njit(**_J)
def fw_init_kernel(st: np.ndarray, prm: np.ndarray, vbat: float) -> None:
    """controllerINDIInit(): zero ν, u_act, u_in; re-create all filters (histories 0) with the
    *current* filt_cutoff values; reset the PID position controller. T_c/T0 are not reset."""
    st[FS_NU:FS_NU + 3] = 0.0
    st[FS_UACT:FS_UACT + 3] = 0.0
    st[FS_UIN:FS_UIN + 3] = 0.0
    fw_filter_coeffs(prm[IP_FILT], _DT_ATT, st[FS_COEF_PQ:FS_COEF_PQ + 5])
    fw_filter_coeffs(prm[IP_FILT_R], _DT_ATT, st[FS_COEF_R:FS_COEF_R + 5])
    fw_filter_coeffs(N.POSITION_INDI_FILT_CUTOFF, _DT_ATT, st[FS_COEF_OUT:FS_COEF_OUT + 5])
    st[FS_RATE_H:FS_RATE_H + 12] = 0.0
    st[FS_U_H:FS_U_H + 12] = 0.0
    st[FS_DDXI_H:FS_DDXI_H + 12] = 0.0
    st[FS_ANG_H:FS_ANG_H + 12] = 0.0
    st[FS_THR_H:FS_THR_H + 4] = 0.0
    if st[FS_VBATF] == 0.0:
        st[FS_VBATF] = vbat
    pos_pid_reset_kernel(st[FS_PID:FS_PID + N_POSPID_STATE], 0.0, 0.0, 0.0, True)


@nb.njit(**_J)
def fw_preload_in_flight_kernel(st: np.ndarray, inp: np.ndarray) -> None:
    """NOT firmware behaviour: start as if already hovering (simulations that begin in the air).

    Filter histories at steady state on the current inputs, and the outer thrust chain
    (T_inner, T_inner_f, T_incremented, actuatorThrust) at the hover command g/K_thr.
    """
    sgn = (1.0, -1.0, -1.0)
    th = _G / N.K_THR
    for i in range(3):
        body = sgn[i] * inp[FI_GYRO + i] * _DEG
        for j in range(4):
            st[FS_RATE_H + N_HIST * i + j] = body
            st[FS_DDXI_H + N_HIST * i + j] = sgn[i] * inp[FI_ACC + i] * _G
        ang = inp[FI_ATT + i] * _DEG * (-1.0 if i == 2 else 1.0)
        for j in range(4):
            st[FS_ANG_H + N_HIST * i + j] = ang
    for j in range(4):
        st[FS_THR_H + j] = th
    st[FS_TINNER] = th
    st[FS_TINNERF] = th
    st[FS_TINC] = th
    st[FS_REFOUT + 2] = th
    st[FS_ACTTHRUST] = th
    st[FS_ATTDES + 2] = -inp[FI_ATT + 2] * _DEG


@nb.njit(**_J)
def _outer(st: np.ndarray, prm: np.ndarray, inp: np.ndarray, sp: np.ndarray) -> None:
    """positionControllerINDI (firmware-indi.md 2.1), NED-ish = (x, -y, -z) of ENU."""
    sgn = (1.0, -1.0, -1.0)
    c = st[FS_COEF_OUT:FS_COEF_OUT + 5]
    for i in range(3):  # 1-4
        st[FS_POSS + i] = sgn[i] * inp[FI_POS + i]
        st[FS_VELS + i] = sgn[i] * inp[FI_VEL + i]
        st[FS_VELREF + i] = sgn[i] * sp[FSP_VEL + i]
        if sp[FSP_MODE + i] == N.MODE_ABS:
            st[FS_POSREF + i] = sgn[i] * sp[FSP_POS + i]
            st[FS_VELREF + i] = prm[IP_KXI + i] * (st[FS_POSREF + i] - st[FS_POSS + i])
        st[FS_ACCREF + i] = prm[IP_KDXI + i] * (st[FS_VELREF + i] - st[FS_VELS + i])
        st[FS_ACCS + i] = sgn[i] * inp[FI_ACC + i] * _G  # 5
        st[FS_ACCF + i] = biquad_step(c, st, FS_DDXI_H + N_HIST * i, st[FS_ACCS + i])
    st[FS_ANGS] = inp[FI_ATT] * _DEG  # 6
    st[FS_ANGS + 1] = inp[FI_ATT + 1] * _DEG
    st[FS_ANGS + 2] = -inp[FI_ATT + 2] * _DEG
    for i in range(3):
        st[FS_ANGF + i] = biquad_step(c, st, FS_ANG_H + N_HIST * i, st[FS_ANGS + i])
    ph, th, ps = st[FS_ANGF], st[FS_ANGF + 1], st[FS_ANGF + 2]
    cf, sf, ct, s_t, cp, sp_ = (math.cos(ph), math.sin(ph), math.cos(th), math.sin(th),
                                math.cos(ps), math.sin(ps))
    R = st[FS_WK:FS_WK + 9]  # 7: M_OB from the filtered angles (row-major, scratch in state)
    R[0] = ct * cp
    R[1] = sf * s_t * cp - cf * sp_
    R[2] = cf * s_t * cp + sf * sp_
    R[3] = ct * sp_
    R[4] = sf * s_t * sp_ + cf * cp
    R[5] = cf * s_t * sp_ - sf * cp
    R[6] = -s_t
    R[7] = sf * ct
    R[8] = cf * ct
    for i in range(3):
        a = R[3 * i] * st[FS_ACCF] + R[3 * i + 1] * st[FS_ACCF + 1] + R[3 * i + 2] * st[FS_ACCF + 2]
        st[FS_ACCFT + i] = a + (_G if i == 2 else 0.0)
        st[FS_ACCERR + i] = st[FS_ACCREF + i] - st[FS_ACCFT + i]  # 8
    G = st[FS_WK + 9:FS_WK + 18]  # 9: T/m replaced by g; thrust column R e_z (input −T/m)
    G[0] = (cf * sp_ - sf * s_t * cp) * (-_G)
    G[1] = (cf * ct * cp) * (-_G)
    G[2] = sf * sp_ + cf * s_t * cp
    G[3] = (-cf * cp - sf * s_t * sp_) * (-_G)
    G[4] = (cf * ct * sp_) * (-_G)
    G[5] = -sf * cp + cf * s_t * sp_
    G[6] = (-sf * ct) * (-_G)
    G[7] = (-cf * s_t) * (-_G)
    G[8] = cf * ct
    A = st[FS_WK + 18:FS_WK + 27]  # 10: (GᵀG)⁻¹Gᵀ by cofactors (no regularisation)
    for i in range(3):
        for j in range(3):
            A[3 * i + j] = G[i] * G[j] + G[3 + i] * G[3 + j] + G[6 + i] * G[6 + j]
    a11, a12, a13, a21, a22, a23 = A[0], A[1], A[2], A[3], A[4], A[5]
    a31, a32, a33 = A[6], A[7], A[8]
    det = ((a11 * a22 * a33 + a12 * a23 * a31 + a21 * a32 * a13)
           - (a13 * a22 * a31 + a11 * a32 * a23 + a12 * a21 * a33))
    Ai = st[FS_WK + 27:FS_WK + 36]
    Ai[0] = (a22 * a33 - a23 * a32) / det
    Ai[1] = (a13 * a32 - a12 * a33) / det
    Ai[2] = (a12 * a23 - a13 * a22) / det
    Ai[3] = (a23 * a31 - a21 * a33) / det
    Ai[4] = (a11 * a33 - a13 * a31) / det
    Ai[5] = (a13 * a21 - a11 * a23) / det
    Ai[6] = (a21 * a32 - a22 * a31) / det
    Ai[7] = (a12 * a31 - a11 * a32) / det
    Ai[8] = (a11 * a22 - a12 * a21) / det
    Gi = st[FS_WK + 36:FS_WK + 45]  # (GᵀG)⁻¹ Gᵀ
    for i in range(3):
        for j in range(3):
            Gi[3 * i + j] = (Ai[3 * i] * G[3 * j] + Ai[3 * i + 1] * G[3 * j + 1]
                             + Ai[3 * i + 2] * G[3 * j + 2])
    e0, e1, e2 = st[FS_ACCERR], st[FS_ACCERR + 1], st[FS_ACCERR + 2]
    st[FS_PHIT] = Gi[0] * e0 + Gi[1] * e1 + Gi[2] * e2  # 11
    st[FS_THETAT] = Gi[3] * e0 + Gi[4] * e1 + Gi[5] * e2
    st[FS_TT] = -(Gi[6] * e0 + Gi[7] * e1 + Gi[8] * e2) / N.K_THR
    st[FS_TINNERF] = biquad_step(c, st, FS_THR_H, st[FS_TINC])  # 12: H then A
    st[FS_TINNER] = st[FS_TINNER] + N.ALPHA_POS * (st[FS_TINNERF] - st[FS_TINNER])
    st[FS_TINC] = st[FS_TT] + st[FS_TINNER]  # 13
    st[FS_CMDPHI] = ph + st[FS_PHIT]  # 14
    st[FS_CMDTHETA] = th + st[FS_THETAT]
    st[FS_TINC] = _clamp(st[FS_TINC], N.MIN_THRUST, N.MAX_THRUST)
    lim = prm[IP_PQCLAMP] * _DEG
    st[FS_CMDPHI] = _clamp(st[FS_CMDPHI], -lim, lim)
    st[FS_CMDTHETA] = _clamp(st[FS_CMDTHETA], -lim, lim)
    st[FS_REFOUT] = st[FS_CMDPHI]  # 15
    st[FS_REFOUT + 1] = st[FS_CMDTHETA]
    st[FS_REFOUT + 2] = st[FS_TINC]


@nb.njit(**_J)
def fw_tick_kernel(st: np.ndarray, prm: np.ndarray, inp: np.ndarray, sp: np.ndarray) -> None:
    """One 1 kHz tick: controllerINDI + power distribution; outputs in st[FS_CTRL], st[FS_PWM]."""
    step = st[FS_STEP] + 1.0
    st[FS_STEP] = step
    att_tick = step % 2.0 == 0.0
    outer_on = prm[IP_OUTER] != 0.0
    m = sp[FSP_MODE:FSP_MODE + 6]
    if att_tick:  # 1: yaw reference (rate mode: the radian/degree collapse quirk)
        if m[5] == N.MODE_VELOCITY:
            st[FS_ATTDES + 2] = cap_angle(st[FS_ATTDES + 2] + sp[FSP_RATE + 2] * _DT_ATT) * _DEG
        else:
            st[FS_ATTDES + 2] = -cap_angle(sp[FSP_ATT + 2]) * _DEG
    if step % 10.0 == 0.0 and not outer_on:  # 2: legacy PID position loop (degrees!)
        out3 = st[FS_WK + 45:FS_WK + 48]
        pos_pid_step_kernel(st[FS_PID:FS_PID + N_POSPID_STATE], prm[N_IP:N_IP + N_PIDP], inp, sp,
                            out3)
        st[FS_ACTTHRUST] = out3[0]
        st[FS_ATTDES] = out3[1]  # degrees stored where INDI expects radians (firmware bug)
        st[FS_ATTDES + 1] = out3[2]
    if att_tick:
        if outer_on:  # 3
            _outer(st, prm, inp, sp)
        if m[2] == N.MODE_DISABLE:  # 4: references
            st[FS_ACTTHRUST] = sp[FSP_THRUST]
        elif outer_on:
            st[FS_ACTTHRUST] = st[FS_REFOUT + 2]
        if m[0] == N.MODE_DISABLE:
            st[FS_ATTDES] = sp[FSP_ATT] * _DEG
        elif outer_on:
            st[FS_ATTDES] = st[FS_REFOUT]
        if m[1] == N.MODE_DISABLE:
            st[FS_ATTDES + 1] = sp[FSP_ATT + 1] * _DEG
        elif outer_on:
            st[FS_ATTDES + 1] = st[FS_REFOUT + 1]
        # 5: attitude P on unfiltered estimator angles (NED signs)
        st[FS_RATEDES] = prm[IP_ERR] * (st[FS_ATTDES] - inp[FI_ATT] * _DEG)
        st[FS_RATEDES + 1] = prm[IP_ERR + 1] * (st[FS_ATTDES + 1] - inp[FI_ATT + 1] * _DEG)
        st[FS_RATEDES + 2] = prm[IP_ERR + 2] * (st[FS_ATTDES + 2] + inp[FI_ATT + 2] * _DEG)
        if m[3] == N.MODE_VELOCITY:
            st[FS_RATEDES] = sp[FSP_RATE] * _DEG
        if m[4] == N.MODE_VELOCITY:
            st[FS_RATEDES + 1] = sp[FSP_RATE + 1] * _DEG
        st[FS_BODY] = inp[FI_GYRO] * _DEG  # 6: FLU deg/s -> FRD rad/s, filter
        st[FS_BODY + 1] = -inp[FI_GYRO + 1] * _DEG
        st[FS_BODY + 2] = -inp[FI_GYRO + 2] * _DEG
        for i in range(3):
            c = st[FS_COEF_PQ:FS_COEF_PQ + 5] if i < 2 else st[FS_COEF_R:FS_COEF_R + 5]
            j = FS_RATE_H + N_HIST * i
            biquad_step(c, st, j, st[FS_BODY + i])
            st[FS_RATED + i] = (st[j + 2] - st[j + 3]) * N.ATTITUDE_RATE  # 7
            biquad_step(c, st, FS_U_H + N_HIST * i, st[FS_UACT + i])  # 8
            st[FS_NU + i] = prm[IP_RATE + i] * (st[FS_RATEDES + i] - st[FS_BODY + i])  # 9
        st[FS_DU] = (st[FS_NU] - st[FS_RATED]) / prm[IP_G1P]  # 10
        st[FS_DU + 1] = (st[FS_NU + 1] - st[FS_RATED + 1]) / prm[IP_G1Q]
        st[FS_DU + 2] = ((st[FS_NU + 2] - st[FS_RATED + 2] + prm[IP_G2] * st[FS_DU + 2])
                         / (prm[IP_G1R] + prm[IP_G2]))
        b = prm[IP_BOUND]
        for i in range(3):  # 11, 12
            v = st[FS_U_H + N_HIST * i + 2] + st[FS_DU + i]
            # as the firmware's clamp(): ±inf -> ±bound_ctrl_input, NaN passes (comparisons
            # false) and becomes 0 only at the int16 conversion (power.trunc_int16)
            st[FS_UIN + i] = _clamp(v, -b, b)
            st[FS_UACT + i] = st[FS_UACT + i] + prm[IP_ACT + i] * (st[FS_UIN + i] - st[FS_UACT + i])
    st[FS_THRUST] = st[FS_ACTTHRUST]  # 13
    if st[FS_THRUST] < prm[IP_THR_THRESHOLD]:  # 14: low-thrust reset (every tick)
        st[FS_NU:FS_NU + 3] = 0.0
        st[FS_UACT:FS_UACT + 3] = 0.0
        st[FS_UIN:FS_UIN + 3] = 0.0
        if st[FS_THRUST] == 0.0:
            pos_pid_reset_kernel(st[FS_PID:FS_PID + N_POSPID_STATE], inp[FI_POS], inp[FI_POS + 1],
                                 inp[FI_POS + 2], False)
            st[FS_ATTDES + 2] = -inp[FI_ATT + 2]  # degrees (overwritten at the next update)
    st[FS_CTRL] = st[FS_THRUST]  # 15: control_t (roll/pitch/yaw int16)
    for i in range(3):
        st[FS_CTRL + 1 + i] = power.trunc_int16(st[FS_UIN + i])
    st[FS_VBATF] = power.vbat_filter(st[FS_VBATF], inp[FI_VBAT])  # output chain (4.3)
    power.power_step_kernel(st[FS_CTRL], st[FS_CTRL + 1], st[FS_CTRL + 2], st[FS_CTRL + 3],
                            st[FS_VBATF], st[FS_MREQ:FS_MREQ + 4], st[FS_PWM:FS_PWM + 4])


@nb.njit(**_J)
def fw_tick_batch(S: np.ndarray, prm: np.ndarray, I: np.ndarray, SP: np.ndarray) -> None:
    """fw_tick_kernel over a flat batch (inputs/setpoints broadcast from one row)."""
    ni, ns = I.shape[0], SP.shape[0]
    for k in range(S.shape[0]):
        fw_tick_kernel(S[k], prm, I[k if ni > 1 else 0], SP[k if ns > 1 else 0])
