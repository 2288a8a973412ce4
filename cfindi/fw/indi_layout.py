"""Flat layouts of the firmware-form INDI: inputs, setpoint, state, and log-name -> state slot.

Inputs are in the firmware's own units and frames (ENU world, FLU body, degrees, legacy pitch,
gyro deg/s, acc g), exactly what ``state_t``/``sensorData_t``/``setpoint_t`` hold; use
:mod:`cfindi.frames` (or :func:`cfindi.fw.indi.fw_inputs_from_ned`) to build them.
"""
from __future__ import annotations

# ---- inputs (..., N_FI): state_t + sensorData_t + battery ----------------------------------
FI_POS = 0  #: 3 state.position [m, ENU]
FI_VEL = 3  #: 3 state.velocity [m/s, ENU]
FI_ATT = 6  #: 3 state.attitude roll, pitch (legacy: + nose up), yaw [deg]
FI_GYRO = 9  #: 3 sensors.gyro [deg/s, FLU]
FI_ACC = 12  #: 3 sensors.acc [g, FLU, +1 on z at rest]
FI_VBAT = 15  #: supply voltage [V]
N_FI = 16

# ---- setpoint_t (..., N_FSP) ---------------------------------------------------------------
FSP_MODE = 0  #: 6 modes x, y, z, roll, pitch, yaw (names.MODE_DISABLE/ABS/VELOCITY)
FSP_POS = 6  #: 3 position [m, ENU]
FSP_VEL = 9  #: 3 velocity [m/s, ENU world]
FSP_ATT = 12  #: 3 attitude roll, pitch, yaw [deg] (pitch as the packet carries it)
FSP_RATE = 15  #: 3 attitudeRate roll, pitch, yaw [deg/s]
FSP_THRUST = 18  #: thrust [motor units]
FSP_VEL_BODY = 19  #: velocity_body flag (1.0 = body-frame velocities; hover packets)
N_FSP = 20

# ---- state (..., N_FS) ---------------------------------------------------------------------
_names: dict[str, int] = {}
_off = 0


def _alloc(name: str, n: int = 1) -> int:
    global _off
    _names[name] = _off
    _off += n
    return _names[name]


FS_STEP = _alloc("step")  # stabilizerStep (1-based after the first tick)
FS_COEF_PQ = _alloc("coef_pq", 5)  # inner Butterworth for p, q (set at init from filt_cutoff)
FS_COEF_R = _alloc("coef_r", 5)
FS_COEF_OUT = _alloc("coef_out", 5)  # outer 8 Hz Butterworth
FS_RATE_H = _alloc("rate_h", 12)  # indi.rate[3] histories [x1, x2, y1, y2]
FS_U_H = _alloc("u_h", 12)  # indi.u[3]
FS_UACT = _alloc("u_act_dyn", 3)
FS_UIN = _alloc("u_in", 3)
FS_DU = _alloc("du", 3)
FS_NU = _alloc("angular_accel_ref", 3)
FS_RATED = _alloc("rate_d", 3)
FS_BODY = _alloc("body_rates", 3)
FS_ATTDES = _alloc("attitudeDesired", 3)  # roll, pitch [rad]; yaw [rad] (deg after a reset)
FS_RATEDES = _alloc("rateDesired", 3)
FS_ACTTHRUST = _alloc("actuatorThrust")
FS_THRUST = _alloc("indi_thrust")
FS_DDXI_H = _alloc("ddxi_h", 12)
FS_ANG_H = _alloc("ang_h", 12)
FS_THR_H = _alloc("thr_h", 4)
FS_POSREF = _alloc("positionRef", 3)
FS_VELREF = _alloc("velocityRef", 3)
FS_POSS = _alloc("posS", 3)
FS_VELS = _alloc("velS", 3)
FS_ACCREF = _alloc("linear_accel_ref", 3)
FS_ACCS = _alloc("linear_accel_s", 3)
FS_ACCF = _alloc("linear_accel_f", 3)
FS_ACCFT = _alloc("linear_accel_ft", 3)
FS_ACCERR = _alloc("linear_accel_err", 3)
FS_ANGS = _alloc("attitude_s", 3)
FS_ANGF = _alloc("attitude_f", 3)
FS_PHIT = _alloc("phi_tilde")
FS_THETAT = _alloc("theta_tilde")
FS_TT = _alloc("T_tilde")
FS_TINNER = _alloc("T_inner")
FS_TINNERF = _alloc("T_inner_f")
FS_TINC = _alloc("T_incremented")
FS_CMDPHI = _alloc("attitude_c_phi")
FS_CMDTHETA = _alloc("attitude_c_theta")
FS_REFOUT = _alloc("refOuterINDI", 3)
FS_CTRL = _alloc("control", 4)  # control.thrust (float), roll, pitch, yaw (int16 values)
FS_VBATF = _alloc("vbat_filtered")
FS_MREQ = _alloc("motor_req", 4)  # motor.m1req..m4req (int32)
FS_PWM = _alloc("motor_pwm", 4)  # motor.m1..m4 (uint16)
FS_PID = _alloc("pid_pos", 66)  # legacy PID position-controller state (outerLoopActive = 0)
FS_WK = _alloc("scratch", 48)  # kernel scratch (3x3 matrices), no meaning between ticks
N_FS = _off
STATE_SLOTS: dict[str, int] = dict(_names)

#: firmware log name -> state slot (the r_roll/r_pitch/r_yaw bug is reproduced: all read p).
LOG_SLOT: dict[str, int] = {
    "ctrlINDI.cmd_thrust": FS_THRUST,
    "ctrlINDI.cmd_roll": FS_UIN, "ctrlINDI.cmd_pitch": FS_UIN + 1, "ctrlINDI.cmd_yaw": FS_UIN + 2,
    "ctrlINDI.r_roll": FS_BODY, "ctrlINDI.r_pitch": FS_BODY, "ctrlINDI.r_yaw": FS_BODY,
    "ctrlINDI.u_act_dyn_p": FS_UACT, "ctrlINDI.u_act_dyn_q": FS_UACT + 1,
    "ctrlINDI.u_act_dyn_r": FS_UACT + 2,
    "ctrlINDI.du_p": FS_DU, "ctrlINDI.du_q": FS_DU + 1, "ctrlINDI.du_r": FS_DU + 2,
    "ctrlINDI.ang_accel_ref_p": FS_NU, "ctrlINDI.ang_accel_ref_q": FS_NU + 1,
    "ctrlINDI.ang_accel_ref_r": FS_NU + 2,
    "ctrlINDI.rate_d[0]": FS_RATED, "ctrlINDI.rate_d[1]": FS_RATED + 1,
    "ctrlINDI.rate_d[2]": FS_RATED + 2,
    "ctrlINDI.uf_p": FS_U_H + 2, "ctrlINDI.uf_q": FS_U_H + 6, "ctrlINDI.uf_r": FS_U_H + 10,
    "ctrlINDI.Omega_f_p": FS_RATE_H + 2, "ctrlINDI.Omega_f_q": FS_RATE_H + 6,
    "ctrlINDI.Omega_f_r": FS_RATE_H + 10,
    "ctrlINDI.n_p": FS_ATTDES, "ctrlINDI.n_q": FS_ATTDES + 1, "ctrlINDI.n_r": FS_ATTDES + 2,
}
for _i, _ax in enumerate("xyz"):
    LOG_SLOT[f"posCtrlIndi.posRef_{_ax}"] = FS_POSREF + _i
    LOG_SLOT[f"posCtrlIndi.velS_{_ax}"] = FS_VELS + _i
    LOG_SLOT[f"posCtrlIndi.velRef_{_ax}"] = FS_VELREF + _i
    LOG_SLOT[f"posCtrlIndi.accRef_{_ax}"] = FS_ACCREF + _i
    LOG_SLOT[f"posCtrlIndi.accS_{_ax}"] = FS_ACCS + _i
    LOG_SLOT[f"posCtrlIndi.accF_{_ax}"] = FS_ACCF + _i
    LOG_SLOT[f"posCtrlIndi.accFT_{_ax}"] = FS_ACCFT + _i
    LOG_SLOT[f"posCtrlIndi.accErr_{_ax}"] = FS_ACCERR + _i
for _i, _ax in enumerate(("roll", "pitch", "yaw")):
    LOG_SLOT[f"posCtrlIndi.angS_{_ax}"] = FS_ANGS + _i
    LOG_SLOT[f"posCtrlIndi.angF_{_ax}"] = FS_ANGF + _i
LOG_SLOT.update({
    "posCtrlIndi.phi_tilde": FS_PHIT, "posCtrlIndi.theta_tilde": FS_THETAT,
    "posCtrlIndi.T_tilde": FS_TT, "posCtrlIndi.T_inner": FS_TINNER,
    "posCtrlIndi.T_inner_f": FS_TINNERF, "posCtrlIndi.T_incremented": FS_TINC,
    "posCtrlIndi.cmd_phi": FS_CMDPHI, "posCtrlIndi.cmd_theta": FS_CMDTHETA,
})
