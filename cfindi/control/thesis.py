"""Thesis-form cascaded INDI controller (inner eq 2.24 + outer eq 2.35) behind the Controller protocol.

State (..., N_STATE) = [inner state (N_SI) | outer state (N_SO) | outer-rate counter].
Output: commanded rotor speeds M1..M4 [rad/s]. The inner loop runs at ``gains.inner_rate_hz``
(call ``step`` at that rate); the outer loop every ``gains.outer_decimation``-th call.
Reference modes (base.R_MODE): position (+ feed-forward), velocity, attitude (roll, pitch, yaw
[rad] and thrust [N] straight to the inner loop; the outer thrust filter then tracks that
command so switching back is bumpless).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from cfindi.control import indi_inner as I
from cfindi.control import indi_outer as O
from cfindi.control.base import (
    MODE_ATTITUDE, N_MEAS, N_REF, OUTPUT_ROTOR_SPEED, R_MODE, R_PITCH, R_ROLL, R_THRUST, R_YAW,
    PureStepMixin, flat2,
)
from cfindi.control.gains import ThesisGains, load_gains
from cfindi.control.mathutil import quat_rotate, quat_to_euler
from cfindi.params.vehicle import VehicleParams

# error_model="numpy": no Python ZeroDivisionError check per division in the per-tick step (a
# zero divisor gives inf/NaN, which the simulator reports as a NaN exit); same IEEE results.
_J = dict(cache=True, fastmath=False, error_model="numpy")

S_INNER = 0
S_OUTER = I.N_SI
S_CNT = I.N_SI + O.N_SO
N_STATE = S_CNT + 1


@nb.njit(**_J)
def _step1(s: np.ndarray, pi: np.ndarray, po: np.ndarray, m: np.ndarray, r: np.ndarray,
           dec: int, u: np.ndarray, wk: np.ndarray, g4: np.ndarray, g3: np.ndarray) -> None:
    acc_ned = wk[0:3]
    si = s[S_INNER:S_INNER + I.N_SI]
    so = s[S_OUTER:S_OUTER + O.N_SO]
    qx, qy, qz, qw = m[6], m[7], m[8], m[9]
    phi, theta, psi = quat_to_euler(qx, qy, qz, qw)
    attitude_mode = r[R_MODE] == MODE_ATTITUDE
    cnt = int(s[S_CNT])
    if cnt == 0:
        quat_rotate(qx, qy, qz, qw, m[13:16], acc_ned)
        acc_ned[2] += po[O.PO_G]
        O.outer_step1(so, po, m[0:3], m[3:6], acc_ned, phi, theta, psi, r, si[I.SI_TF],
                      wk[3:3 + O.N_WK_OUTER], g3[0], g3[1])
    s[S_CNT] = float((cnt + 1) % dec)
    if attitude_mode:
        phic, thetac, tc = r[R_ROLL], r[R_PITCH], r[R_THRUST]
        so[O.SO_CMD] = phic
        so[O.SO_CMD + 1] = thetac
        so[O.SO_CMD + 2] = tc
    else:
        phic, thetac, tc = so[O.SO_CMD], so[O.SO_CMD + 1], so[O.SO_CMD + 2]
    I.inner_step1(si, pi, m[10:13], phi, theta, psi, m[16:20], phic, thetac, r[R_YAW], tc, u,
                  wk[3:3 + I.N_WK_INNER], g4[0], g4[1])


N_WK = 3 + max(O.N_WK_OUTER, I.N_WK_INNER)
PARALLEL_THRESHOLD = 2048  #: batches at least this large use the prange kernel


@nb.njit(**_J)
def _batch(S: np.ndarray, pi: np.ndarray, po: np.ndarray, M: np.ndarray, R: np.ndarray,
           dec: int, U: np.ndarray) -> None:
    wk = np.empty(N_WK)
    g4 = np.empty((2, 4, 4))
    g3 = np.empty((2, 3, 3))
    nm, nr = M.shape[0], R.shape[0]
    for k in range(S.shape[0]):
        _step1(S[k], pi, po, M[k if nm > 1 else 0], R[k if nr > 1 else 0], dec, U[k], wk, g4, g3)


@nb.njit(**_J, parallel=True)
def _batch_par(S: np.ndarray, pi: np.ndarray, po: np.ndarray, M: np.ndarray, R: np.ndarray,
               dec: int, U: np.ndarray) -> None:
    n = S.shape[0]
    nm, nr = M.shape[0], R.shape[0]
    nchunk = 64
    size = (n + nchunk - 1) // nchunk
    for c in nb.prange(nchunk):
        wk = np.empty(N_WK)
        g4 = np.empty((2, 4, 4))
        g3 = np.empty((2, 3, 3))
        for k in range(c * size, min(n, (c + 1) * size)):
            _step1(S[k], pi, po, M[k if nm > 1 else 0], R[k if nr > 1 else 0], dec, U[k], wk, g4,
                   g3)


@nb.njit(**_J)
def _init_batch(S: np.ndarray, pi: np.ndarray, M: np.ndarray, thrust_default: float,
                w_hover: float) -> None:
    w = np.empty(4)
    for k in range(S.shape[0]):
        m = M[k if M.shape[0] > 1 else 0]
        phi, theta, psi = quat_to_euler(m[6], m[7], m[8], m[9])
        for j in range(4):
            w[j] = m[16 + j] if np.isfinite(m[16 + j]) else w_hover
        s = S[k]
        I.inner_init1(s[S_INNER:S_INNER + I.N_SI], pi, m[10:13], w)
        t = I.model_thrust(pi, w) if np.isfinite(m[16]) else thrust_default
        O.outer_init1(s[S_OUTER:S_OUTER + O.N_SO], phi, theta, psi, t)
        s[S_CNT] = 0.0


class ThesisINDI(PureStepMixin):
    """Cascaded thesis INDI. ``ThesisINDI(load_vehicle('thesis'), load_gains('thesis'))``."""

    name = "thesis-indi"
    output = OUTPUT_ROTOR_SPEED
    n_state = N_STATE

    def __init__(self, vehicle: VehicleParams, gains: ThesisGains | None = None) -> None:
        self.vehicle = vehicle
        self.gains = gains if gains is not None else load_gains("thesis")
        self.rate_hz = self.gains.inner_rate_hz
        self.decimation = self.gains.outer_decimation
        self.p_inner = I.inner_params(vehicle, self.gains)
        self.p_outer = O.outer_params(self.gains, vehicle.mass, vehicle.gravity,
                                      vehicle.max_thrust())
        O.set_actuator_tau(self.p_outer, vehicle.motor_tau, self.gains.outer_rate_hz)

    def init(self, batch_shape: tuple[int, ...] = (), meas: np.ndarray | None = None) -> np.ndarray:
        """Initial state: steady hover of the model, or steady at ``meas`` (..., N_MEAS) if given.

        Rotor filters start at the measured rotor speeds when finite, else at hover speed.
        """
        S = np.zeros(tuple(batch_shape) + (N_STATE,))
        if meas is None:
            meas = np.zeros(N_MEAS)
            meas[9] = 1.0
            meas[13:16] = (0.0, 0.0, -self.vehicle.gravity)
            meas[16:20] = np.nan
        M = flat2(meas, N_MEAS)
        _init_batch(S.reshape(-1, N_STATE), self.p_inner, M,
                    self.vehicle.mass * self.vehicle.gravity, self.vehicle.hover_rotor_speed())
        return S

    # step(): PureStepMixin (pure wrapper over step_inplace; Ω_c (..., 4) [rad/s] out).

    def step_inplace(self, state: np.ndarray, meas: np.ndarray, ref: np.ndarray,
                     u_out: np.ndarray) -> None:
        """In-place step (state, u_out C-contiguous float64; meas/ref broadcast from 1 row)."""
        S = state.reshape(-1, N_STATE)
        kern = _batch_par if S.shape[0] >= PARALLEL_THRESHOLD else _batch
        kern(S, self.p_inner, self.p_outer, flat2(meas, N_MEAS), flat2(ref, N_REF),
             self.decimation, u_out.reshape(-1, 4))

    def log(self, state: np.ndarray) -> dict[str, np.ndarray]:
        """Internal signals: inner ν, ω_ref, ω̇_f, Ω_f, Ω_c, T_f; outer commands and increments."""
        s = np.asarray(state)
        si, so = S_INNER, S_OUTER
        out: dict[str, np.ndarray] = {}
        for k, ax in enumerate("pqr"):
            out[f"nu_{ax}"] = s[..., si + I.SI_NU + k]
            out[f"rate_ref_{ax}"] = s[..., si + I.SI_WREF + k]
            out[f"ang_acc_f_{ax}"] = s[..., si + I.SI_WDOT + k]
            out[f"rate_f_{ax}"] = s[..., si + I.SI_WF + k]
        for j in range(4):
            out[f"omega_f_m{j + 1}"] = s[..., si + I.SI_OMF + j]
            out[f"omega_c_m{j + 1}"] = s[..., si + I.SI_OMC + j]
            out[f"omega_model_m{j + 1}"] = s[..., si + I.SI_OMA + j]
        out["thrust_f"] = s[..., si + I.SI_TF]
        for k, ax in enumerate("xyz"):
            out[f"vel_ref_{ax}"] = s[..., so + O.SO_VREF + k]
            out[f"acc_ref_{ax}"] = s[..., so + O.SO_AREF + k]
            out[f"acc_f_{ax}"] = s[..., so + O.SO_AF + k]
        out["roll_cmd"] = s[..., so + O.SO_CMD]
        out["pitch_cmd"] = s[..., so + O.SO_CMD + 1]
        out["thrust_cmd"] = s[..., so + O.SO_CMD + 2]
        out["roll_tilde"] = s[..., so + O.SO_TIL]
        out["pitch_tilde"] = s[..., so + O.SO_TIL + 1]
        out["thrust_tilde"] = s[..., so + O.SO_TIL + 2]
        out["thrust0"] = s[..., so + O.SO_T0]
        out["roll_f"] = s[..., so + O.SO_ANGF]
        out["pitch_f"] = s[..., so + O.SO_ANGF + 1]
        out["yaw_f"] = s[..., so + O.SO_ANGF + 2]
        return out
