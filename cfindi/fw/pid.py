"""The firmware's cascaded PID controller (``stabilizer.controller = 1``) as a baseline.

``controller_pid.c`` + ``position_controller_pid.c`` (100 Hz: position PID -> velocity PID ->
roll/pitch [deg] and thrust) + ``attitude_pid_controller.c`` (500 Hz: attitude PID -> rate
PID -> int16 roll/pitch/yaw) + the legacy mixer chain (cfindi.fw.power), with the CF2 default
gains of :mod:`cfindi.fw.names` (``PID_PARAMS``). ``pid.c``: error = desired − measured (yaw
wrapped ±180), derivative on the measurement, integral clamped to iLimit, feed-forward kff·desired,
output clamped to outputLimit when non-zero. The position/velocity D terms pass a 20 Hz lpf2p.
Units are the firmware's (degrees, deg/s, ENU/FLU, legacy pitch + nose up).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from cfindi.fw import names as N
from cfindi.fw import power
from cfindi.fw.indi_layout import (
    FI_ATT, FI_GYRO, FI_POS, FI_VBAT, FI_VEL, FSP_ATT, FSP_MODE, FSP_POS, FSP_RATE, FSP_THRUST, FSP_VEL,
    FSP_VEL_BODY,
)

_J = dict(cache=True, fastmath=False)

# ---- one PID object: state slots --------------------------------------------------------
P_DES, P_ERR, P_PREV, P_INTEG, P_DERIV, P_OUTP, P_OUTI, P_OUTD, P_OUTFF, P_D1, P_D2 = range(11)
NPS = 11
# position-controller state: pidX, pidY, pidZ, pidVX, pidVY, pidVZ
N_POSPID_STATE = 6 * NPS
N_PIDP = len(N.PID_POS_PARAMS)  # 31
N_PIDA = len(N.PID_ATT_PARAMS)  # 25
_IB, _IM, _RL, _PL, _VM = 24, 25, 26, 27, 29  # thrustBase, thrustMin, rLimit, pLimit, xVelMax
_DT_POS = 1.0 / N.POSITION_RATE
_DT_ATT = 1.0 / N.ATTITUDE_RATE


def _lpf2p_coeffs(rate: float, cutoff: float) -> tuple[float, float, float, float, float]:
    fr = rate / cutoff
    ohm = math.tan(math.pi / fr)
    c = 1.0 + 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm
    b0 = ohm * ohm / c
    return b0, 2.0 * b0, b0, 2.0 * (ohm * ohm - 1.0) / c, (1.0 - 2.0 * math.cos(math.pi / 4.0) * ohm
                                                          + ohm * ohm) / c


_LB0, _LB1, _LB2, _LA1, _LA2 = _lpf2p_coeffs(N.POSITION_RATE, N.PID_POS_FILT_CUTOFF)


@nb.njit(**_J)
def pid_update(s: np.ndarray, kp: float, ki: float, kd: float, kff: float, ilim: float,
               olim: float, dt: float, dfilt: bool, measured: float, yaw: bool) -> float:
    """pidUpdate of one PID whose state is ``s`` (NPS slots); returns the output."""
    err = s[P_DES] - measured
    delta = -(measured - s[P_PREV])
    if yaw:
        if err > 180.0:
            err -= 360.0
        elif err < -180.0:
            err += 360.0
        if delta > 180.0:
            delta -= 360.0
        elif delta < -180.0:
            delta += 360.0
    s[P_ERR] = err
    s[P_OUTP] = kp * err
    d = delta / dt
    if dfilt:  # lpf2pApply (DF-II)
        d0 = d - s[P_D1] * _LA1 - s[P_D2] * _LA2
        d = d0 * _LB0 + s[P_D1] * _LB1 + s[P_D2] * _LB2
        s[P_D2] = s[P_D1]
        s[P_D1] = d0
    if not math.isfinite(d):
        d = 0.0
    s[P_DERIV] = d
    s[P_OUTD] = kd * d
    s[P_INTEG] += err * dt
    if ilim != 0.0:
        s[P_INTEG] = min(max(s[P_INTEG], -ilim), ilim)
    s[P_OUTI] = ki * s[P_INTEG]
    s[P_OUTFF] = kff * s[P_DES]
    out = s[P_OUTP] + s[P_OUTD] + s[P_OUTI] + s[P_OUTFF]
    if olim != 0.0:
        out = min(max(out, -olim), olim)
    s[P_PREV] = measured
    return out


@nb.njit(**_J)
def pid_reset(s: np.ndarray, actual: float) -> None:
    """pidReset(pid, actual)."""
    s[P_ERR] = 0.0
    s[P_PREV] = actual
    s[P_INTEG] = 0.0
    s[P_DERIV] = 0.0


@nb.njit(**_J)
def pos_pid_reset_kernel(ps: np.ndarray, x: float, y: float, z: float, init: bool) -> None:
    """positionControllerResetAllPID(x, y, z) (init=True: also zero filters and desired)."""
    if init:
        ps[:N_POSPID_STATE] = 0.0
    pid_reset(ps[0:NPS], x)
    pid_reset(ps[NPS:2 * NPS], y)
    pid_reset(ps[2 * NPS:3 * NPS], z)
    for k in range(3, 6):
        pid_reset(ps[k * NPS:(k + 1) * NPS], 0.0)


@nb.njit(**_J)
def _run(ps: np.ndarray, k: int, pp: np.ndarray, g0: int, olim: float, setpoint: float,
         measured: float) -> float:
    s = ps[k * NPS:(k + 1) * NPS]
    s[P_DES] = setpoint
    return pid_update(s, pp[g0], pp[g0 + 1], pp[g0 + 2], pp[g0 + 3], N.PID_DEFAULT_ILIMIT, olim,
                      _DT_POS, True, measured, False)


@nb.njit(**_J)
def pos_pid_step_kernel(ps: np.ndarray, pp: np.ndarray, inp: np.ndarray, sp: np.ndarray,
                        out: np.ndarray) -> None:
    """positionController + velocityController (100 Hz): out = [thrust, roll_deg, pitch_deg]."""
    ov = N.PID_LIMIT_OVERHEAD
    yaw = inp[FI_ATT + 2] * math.pi / 180.0
    cy, sy = math.cos(yaw), math.sin(yaw)
    px, py = sp[FSP_POS], sp[FSP_POS + 1]
    sbx = px * cy + py * sy
    sby = -px * sy + py * cy
    stx = inp[FI_POS] * cy + inp[FI_POS + 1] * sy
    sty = -inp[FI_POS] * sy + inp[FI_POS + 1] * cy
    gvx, gvy = sp[FSP_VEL], sp[FSP_VEL + 1]
    vx, vy, vz = gvx, gvy, sp[FSP_VEL + 2]
    body = sp[FSP_VEL_BODY] != 0.0
    if sp[FSP_MODE] == N.MODE_ABS:
        vx = _run(ps, 0, pp, 0, pp[_VM] * ov, sbx, stx)
    elif not body:
        vx = gvx * cy + gvy * sy
    if sp[FSP_MODE + 1] == N.MODE_ABS:
        vy = _run(ps, 1, pp, 4, pp[_VM + 1] * ov, sby, sty)
    elif not body:
        vy = gvy * cy - gvx * sy
    if sp[FSP_MODE + 2] == N.MODE_ABS:
        vz = _run(ps, 2, pp, 8, max(pp[_VM + 2], 0.5) * ov, sp[FSP_POS + 2], inp[FI_POS + 2])
    bvx = inp[FI_VEL] * cy + inp[FI_VEL + 1] * sy
    bvy = -inp[FI_VEL] * sy + inp[FI_VEL + 1] * cy
    pitch = -_run(ps, 3, pp, 12, pp[_PL] * ov, vx, bvx)
    roll = -_run(ps, 4, pp, 16, pp[_RL] * ov, vy, bvy)
    roll = min(max(roll, -pp[_RL]), pp[_RL])
    pitch = min(max(pitch, -pp[_PL]), pp[_PL])
    raw = _run(ps, 5, pp, 20, N.UINT16_MAX / 2 / N.PID_THRUST_SCALE, vz, inp[FI_VEL + 2])
    thrust = raw * N.PID_THRUST_SCALE + pp[_IB]
    if thrust < pp[_IM]:
        thrust = pp[_IM]
    out[0] = min(max(thrust, 0.0), float(N.UINT16_MAX))
    out[1] = roll
    out[2] = pitch


# ---- full PID controller: state layout ----------------------------------------------------
PS_STEP = 0
PS_POS = 1  # N_POSPID_STATE
PS_ATT = PS_POS + N_POSPID_STATE  # 6 PIDs: roll, pitch, yaw attitude; roll, pitch, yaw rate
PS_ATTDES = PS_ATT + 6 * NPS  # 3 attitudeDesired [deg]
PS_RATEDES = PS_ATTDES + 3  # 3 rateDesired [deg/s]
PS_ACTTHRUST = PS_RATEDES + 3
PS_CTRL = PS_ACTTHRUST + 1  # 4 control thrust, roll, pitch, yaw (int16 values)
PS_PREVMODE = PS_CTRL + 4  # 6
PS_VBATF = PS_PREVMODE + 6
PS_MREQ = PS_VBATF + 1  # 4
PS_PWM = PS_MREQ + 4  # 4
N_PS = PS_PWM + 4


@nb.njit(**_J, inline="always")
def _sat_i16(x: float) -> float:
    """saturateSignedInt16: clamp to ±32767, then truncate toward zero."""
    if x > 32767.0:
        return 32767.0
    if x < -32767.0:
        return -32767.0
    return float(math.trunc(x))


@nb.njit(**_J)
def cap_angle(a: float) -> float:
    """capAngle(): wrap an angle [deg] to [-180, 180] (shared with the INDI kernel)."""
    while a > 180.0:
        a -= 360.0
    while a < -180.0:
        a += 360.0
    return a


@nb.njit(**_J)
def _att_run(st: np.ndarray, k: int, pa: np.ndarray, ilim: float, desired: float,
             measured: float, yaw: bool) -> float:
    s = st[PS_ATT + k * NPS:PS_ATT + (k + 1) * NPS]
    s[P_DES] = desired
    g = 4 * k
    return pid_update(s, pa[g], pa[g + 1], pa[g + 2], pa[g + 3], ilim, 0.0, _DT_ATT, False,
                      measured, yaw)


@nb.njit(**_J)
def _reset_all(st: np.ndarray, inp: np.ndarray) -> None:
    """controllerResetAllPids: position PIDs (+ D filters) and attitude/rate PIDs."""
    ps = st[PS_POS:PS_POS + N_POSPID_STATE]
    pos_pid_reset_kernel(ps, inp[FI_POS], inp[FI_POS + 1], inp[FI_POS + 2], False)
    for k in range(6):
        ps[k * NPS + P_D1] = 0.0
        ps[k * NPS + P_D2] = 0.0
    for k in range(3):
        pid_reset(st[PS_ATT + k * NPS:PS_ATT + (k + 1) * NPS], inp[FI_ATT + k])
        pid_reset(st[PS_ATT + (k + 3) * NPS:PS_ATT + (k + 4) * NPS], 0.0)
    st[PS_ATTDES] = inp[FI_ATT]
    st[PS_ATTDES + 1] = inp[FI_ATT + 1]


@nb.njit(**_J)
def pid_init_kernel(st: np.ndarray, vbat: float) -> None:
    """controllerPidInit(): everything zero, supply-voltage filter at ``vbat``."""
    st[:] = 0.0
    st[PS_VBATF] = vbat
    st[PS_PREVMODE:PS_PREVMODE + 6] = -1.0  # the first tick always resets (zero-initialised prev)


@nb.njit(**_J)
def pid_tick_kernel(st: np.ndarray, prm: np.ndarray, inp: np.ndarray, sp: np.ndarray) -> None:
    """One 1 kHz tick of controllerPid + power distribution (prm: names.PID_PARAMS order)."""
    step = st[PS_STEP] + 1.0
    st[PS_STEP] = step
    att = step % 2.0 == 0.0
    m = sp[FSP_MODE:FSP_MODE + 6]
    changed = False
    for i in range(6):
        if m[i] != st[PS_PREVMODE + i]:
            changed = True
        st[PS_PREVMODE + i] = m[i]
    if changed:
        _reset_all(st, inp)
    pa = prm[N_PIDP:N_PIDP + N_PIDA]
    if att:
        if m[5] == N.MODE_VELOCITY:
            st[PS_ATTDES + 2] = cap_angle(st[PS_ATTDES + 2] + sp[FSP_RATE + 2] * _DT_ATT)
            ymd = pa[24]
            if ymd != 0.0:
                d = cap_angle(st[PS_ATTDES + 2] - inp[FI_ATT + 2])
                if d > ymd:
                    st[PS_ATTDES + 2] = inp[FI_ATT + 2] + ymd
                elif d < -ymd:
                    st[PS_ATTDES + 2] = inp[FI_ATT + 2] - ymd
        elif m[5] == N.MODE_ABS:
            st[PS_ATTDES + 2] = sp[FSP_ATT + 2]
        st[PS_ATTDES + 2] = cap_angle(st[PS_ATTDES + 2])
    if step % 10.0 == 0.0:
        out3 = np.empty(3)
        pos_pid_step_kernel(st[PS_POS:PS_POS + N_POSPID_STATE], prm[0:N_PIDP], inp, sp, out3)
        st[PS_ACTTHRUST] = out3[0]
        st[PS_ATTDES] = out3[1]
        st[PS_ATTDES + 1] = out3[2]
    if att:
        if m[2] == N.MODE_DISABLE:
            st[PS_ACTTHRUST] = sp[FSP_THRUST]
        if m[0] == N.MODE_DISABLE or m[1] == N.MODE_DISABLE:
            st[PS_ATTDES] = sp[FSP_ATT]
            st[PS_ATTDES + 1] = sp[FSP_ATT + 1]
        for k in range(3):
            st[PS_RATEDES + k] = _att_run(st, k, pa, N.PID_ATT_ILIMIT[k], st[PS_ATTDES + k],
                                          inp[FI_ATT + k], k == 2)
        if m[3] == N.MODE_VELOCITY:
            st[PS_RATEDES] = sp[FSP_RATE]
        if m[4] == N.MODE_VELOCITY:
            st[PS_RATEDES + 1] = sp[FSP_RATE + 1]
        gy = (inp[FI_GYRO], -inp[FI_GYRO + 1], inp[FI_GYRO + 2])
        for k in range(3):
            o = _att_run(st, k + 3, pa, N.PID_RATE_ILIMIT[k], st[PS_RATEDES + k], gy[k], False)
            st[PS_CTRL + 1 + k] = _sat_i16(o)
        st[PS_CTRL + 3] = -st[PS_CTRL + 3]
    st[PS_CTRL] = st[PS_ACTTHRUST]
    if st[PS_CTRL] == 0.0:
        st[PS_CTRL + 1:PS_CTRL + 4] = 0.0
        _reset_all(st, inp)
        st[PS_ATTDES + 2] = inp[FI_ATT + 2]
    _power_out(st, inp)


@nb.njit(**_J)
def _power_out(st: np.ndarray, inp: np.ndarray) -> None:
    st[PS_VBATF] = power.vbat_filter(st[PS_VBATF], inp[FI_VBAT])
    power.power_step_kernel(st[PS_CTRL], st[PS_CTRL + 1], st[PS_CTRL + 2], st[PS_CTRL + 3],
                      st[PS_VBATF], st[PS_MREQ:PS_MREQ + 4], st[PS_PWM:PS_PWM + 4])
