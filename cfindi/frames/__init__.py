"""THE boundary module: every unit and frame conversion between the firmware/cflib world and the
science core. Each function is elementwise/batched (numpy) and tested in tests/test_frames.py.

Science core: SI, world NED, body FRD, quaternion [qx, qy, qz, qw] body -> world (docs/ARCHITECTURE.md).
Crazyflie firmware: world "ENU" (x, y, z-up; in practice x is wherever the estimator's x points,
not necessarily east), body FLU, degrees, legacy pitch (``stateEstimate.pitch`` + = nose up).

The firmware's own INDI maps its world to "NED" as (x, -y, -z) and its body FLU to FRD as
(x, -y, -z) (firmware-indi.md 1.1, 2.1): a 180 deg rotation about x. We use exactly that mapping
(not the geographic ENU->NED swap), so firmware logs convert the way the onboard controller sees
them. Consequences: roll is unchanged, pitch_NED = -pitch_FLU = +legacy pitch, yaw_NED = -yaw_ENU,
p = gyro.x, q = -gyro.y, r = -gyro.z.

Sections: 1 angles | 2 vectors | 3 quaternions | 4 Euler angles and legacy pitch | 5 body rates |
6 cflib RPYT setpoint | 7 thrust commands | 8 stateEstimateZ int16 | 9 compressed quaternion
(cflib's quatcompress codec) | 10 link-layer helpers | 11 firmware-form controller inputs.
Keep new conversions in the matching section (or a new numbered one) and add their tests.
"""
from __future__ import annotations

import numpy as np

from cfindi.dynamics.rotations import quat_to_euler, quat_to_euler_scalar
from cfindi.errors import ConfigError

# =============================== 1. angles ===================================================
DEG2RAD = np.pi / 180.0
RAD2DEG = 180.0 / np.pi


def deg2rad(a):
    """Degrees -> radians (elementwise)."""
    return np.asarray(a, dtype=float) * DEG2RAD


def rad2deg(a):
    """Radians -> degrees (elementwise)."""
    return np.asarray(a, dtype=float) * RAD2DEG


def wrap_pi(a):
    """Wrap angles [rad] to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def wrap_180(a):
    """Wrap angles [deg] to [-180, 180) (the firmware's capAngle)."""
    return (np.asarray(a, dtype=float) + 180.0) % 360.0 - 180.0


# =============================== 2. vectors ==================================================
_FLIP = np.array([1.0, -1.0, -1.0])


def enu_to_ned(v):
    """Firmware world vector (x, y, z-up) -> NED (x, -y, -z). Its own inverse."""
    return np.asarray(v, dtype=float) * _FLIP


def ned_to_enu(v):
    """NED world vector -> firmware world (x, -y, -z)."""
    return np.asarray(v, dtype=float) * _FLIP


def flu_to_frd(v):
    """Body FLU vector -> body FRD (x, -y, -z)."""
    return np.asarray(v, dtype=float) * _FLIP


def frd_to_flu(v):
    """Body FRD vector -> body FLU (x, -y, -z)."""
    return np.asarray(v, dtype=float) * _FLIP


# =============================== 3. quaternions ==============================================
def quat_enu_to_ned(q):
    """Quaternion [x, y, z, w] body FLU -> world ENU  ->  body FRD -> world NED.

    R_ned = C R_enu C with C = diag(1, -1, -1) (a rotation by pi about x); conjugating a
    quaternion by that rotation negates its y and z components.
    """
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, 1.0])


def quat_ned_to_enu(q):
    """Quaternion body FRD -> NED  ->  body FLU -> firmware world (inverse of quat_enu_to_ned)."""
    return quat_enu_to_ned(q)


# =============================== 4. Euler angles, legacy pitch ================================
def euler_enu_to_ned(rpy):
    """ZYX Euler (roll, pitch, yaw) [rad] of the FLU/ENU attitude -> NED/FRD (roll, -pitch, -yaw)."""
    return np.asarray(rpy, dtype=float) * _FLIP


def euler_ned_to_enu(rpy):
    """NED/FRD Euler (roll, pitch, yaw) [rad] -> FLU/ENU (roll, -pitch, -yaw)."""
    return np.asarray(rpy, dtype=float) * _FLIP


def legacy_pitch_to_ned(pitch_legacy):
    """Firmware legacy pitch (``stateEstimate.pitch``/``stabilizer.pitch``, + nose up) -> NED pitch.

    The legacy value is the negated FLU pitch, which equals the NED pitch: no sign change.
    Units are preserved (convert degrees separately).
    """
    return np.asarray(pitch_legacy, dtype=float) * 1.0


def ned_pitch_to_legacy(pitch_ned):
    """NED pitch -> firmware legacy pitch (identity, see :func:`legacy_pitch_to_ned`)."""
    return np.asarray(pitch_ned, dtype=float) * 1.0


def fw_attitude_to_ned(roll_deg, pitch_legacy_deg, yaw_deg):
    """``stateEstimate.roll/pitch/yaw`` [deg, legacy pitch, ENU yaw] -> NED (roll, pitch, yaw) [rad].

    Returns an array (..., 3).
    """
    return np.stack(np.broadcast_arrays(deg2rad(roll_deg), deg2rad(legacy_pitch_to_ned(pitch_legacy_deg)),
                                        -deg2rad(yaw_deg)), axis=-1)


def ned_to_fw_attitude(rpy_ned):
    """NED (roll, pitch, yaw) [rad] (..., 3) -> (roll_deg, legacy_pitch_deg, yaw_deg) ENU tuple."""
    e = np.asarray(rpy_ned, dtype=float)
    return rad2deg(e[..., 0]), rad2deg(ned_pitch_to_legacy(e[..., 1])), -rad2deg(e[..., 2])


# =============================== 5. body rates ===============================================
def gyro_fw_to_frd(gyro_deg_s):
    """Firmware ``gyro.x/y/z`` [deg/s, FLU] (..., 3) -> FRD body rates p, q, r [rad/s]."""
    return flu_to_frd(deg2rad(gyro_deg_s))


def frd_to_gyro_fw(pqr):
    """FRD body rates [rad/s] (..., 3) -> firmware ``gyro.x/y/z`` [deg/s, FLU]."""
    return rad2deg(frd_to_flu(pqr))


def acc_fw_to_frd(acc_g, g: float = 9.81):
    """Firmware ``acc.x/y/z`` [g, FLU, +1 on z at rest] -> specific force FRD [m/s^2] (-g on z)."""
    return flu_to_frd(np.asarray(acc_g, dtype=float) * g)


def frd_to_acc_fw(f_frd, g: float = 9.81):
    """Specific force FRD [m/s^2] -> firmware ``acc.x/y/z`` [g, FLU]."""
    return frd_to_flu(f_frd) / g


# =============================== 6. cflib RPYT setpoint ======================================
def ned_to_cflib_rpyt(roll, pitch, yaw_rate):
    """NED roll, pitch [rad] and yaw rate [rad/s] -> arguments of cflib ``send_setpoint``
    (roll_deg, pitch_deg, yawrate_deg_s).

    cflib packs ``-pitch`` into the packet (commander.py) and the firmware's INDI uses the packet
    roll/pitch as NED-sense angles; the RPYT commander negates the packet yaw rate into its ENU
    rate setpoint, so a positive argument is a positive (clockwise-from-above) NED yaw rate.
    Hence pitch is negated here, roll and yaw rate are not.
    """
    return rad2deg(roll), -rad2deg(pitch), rad2deg(yaw_rate)


def cflib_rpyt_to_ned(roll_deg, pitch_deg, yawrate_deg_s):
    """Inverse of :func:`ned_to_cflib_rpyt`: cflib arguments -> NED (roll, pitch, yaw_rate) [rad]."""
    return deg2rad(roll_deg), -deg2rad(pitch_deg), deg2rad(yawrate_deg_s)


# =============================== 7. thrust commands ==========================================
CMD_MAX = 65535


def collective_thrust_to_cmd(thrust_n, thrust_max_per_motor: float = 0.12):
    """Collective thrust [N] -> per-motor legacy thrust command 0..65535 (float, clipped).

    With the firmware's battery compensation each motor produces cmd/65535*THRUST_MAX, so four
    motors give 4*cmd/65535*THRUST_MAX (THRUST_MAX = 0.12 N for the CF 2.1+ props,
    firmware-indi.md 4.3). Below cmd ~7000 the real motor output is 0 (THRUST_MIN).
    """
    if not thrust_max_per_motor > 0:
        raise ConfigError(f"thrust_max_per_motor must be > 0, got {thrust_max_per_motor}")
    return np.clip(np.asarray(thrust_n, float) / (4.0 * thrust_max_per_motor) * CMD_MAX, 0.0, CMD_MAX)


def cmd_to_collective_thrust(cmd, thrust_max_per_motor: float = 0.12):
    """Per-motor legacy thrust command 0..65535 -> collective thrust [N] (linear model)."""
    return np.clip(np.asarray(cmd, float), 0.0, CMD_MAX) / CMD_MAX * 4.0 * thrust_max_per_motor


# =============================== 8. stateEstimateZ int16 =====================================
INT16_MIN, INT16_MAX = -32768, 32767
_G_FW = 9.81  # the firmware's compressState uses 9.81 (and 9810 for mm/s^2 in some versions)


def to_int16(v):
    """Float -> int16 as the firmware stores it: truncation toward zero, saturated to int16."""
    return np.clip(np.trunc(np.asarray(v, dtype=float)), INT16_MIN, INT16_MAX).astype(np.int16)


def state_z_pos_to_ned(xyz_mm):
    """``stateEstimateZ.x/y/z`` [mm, firmware world] (..., 3) -> NED position [m]."""
    return enu_to_ned(np.asarray(xyz_mm, dtype=float) / 1000.0)


def ned_pos_to_state_z(pos_ned):
    """NED position [m] -> ``stateEstimateZ.x/y/z`` int16 [mm]."""
    return to_int16(ned_to_enu(pos_ned) * 1000.0)


def state_z_vel_to_ned(vxyz_mm_s):
    """``stateEstimateZ.vx/vy/vz`` [mm/s] -> NED velocity [m/s]."""
    return enu_to_ned(np.asarray(vxyz_mm_s, dtype=float) / 1000.0)


def ned_vel_to_state_z(vel_ned):
    """NED velocity [m/s] -> ``stateEstimateZ.vx/vy/vz`` int16 [mm/s]."""
    return to_int16(ned_to_enu(vel_ned) * 1000.0)


def state_z_acc_to_ned(axyz_mm_s2, g: float = _G_FW):
    """``stateEstimateZ.ax/ay/az`` [mm/s^2; az includes +g] -> NED kinematic acceleration [m/s^2].

    compressState stores az = (state.acc.z + 1)*9.81*1000 with state.acc in g, gravity removed,
    so az ~ +9810 in hover; the kinematic NED acceleration is (ax, -ay, -(az/1000 - g)).
    """
    a = np.asarray(axyz_mm_s2, dtype=float) / 1000.0
    a = a - np.array([0.0, 0.0, g])
    return enu_to_ned(a)


def ned_acc_to_state_z(acc_ned, g: float = _G_FW):
    """NED kinematic acceleration [m/s^2] -> ``stateEstimateZ.ax/ay/az`` int16 [mm/s^2]."""
    a = ned_to_enu(acc_ned) + np.array([0.0, 0.0, g])
    return to_int16(a * 1000.0)


def state_z_rates_to_frd(rates_mrad_s):
    """``stateEstimateZ.rateRoll/ratePitch/rateYaw`` [mrad/s] -> FRD p, q, r [rad/s].

    compressState stores rateRoll = gyro.x, ratePitch = -gyro.y, rateYaw = gyro.z (FLU); so
    p = rateRoll, q = ratePitch, r = -rateYaw.
    """
    r = np.asarray(rates_mrad_s, dtype=float) / 1000.0
    return r * np.array([1.0, 1.0, -1.0])


def frd_rates_to_state_z(pqr):
    """FRD body rates [rad/s] -> ``stateEstimateZ.rateRoll/ratePitch/rateYaw`` int16 [mrad/s]."""
    return to_int16(np.asarray(pqr, dtype=float) * np.array([1.0, 1.0, -1.0]) * 1000.0)


# =============================== 9. compressed quaternion ====================================
# The firmware's quatcompress.h codec (log ``stateEstimateZ.quat``, full-state setpoint packet):
# cflib's own implementation, batched here.
def quat_compress(q):
    """Unit quaternions [x, y, z, w] (..., 4) -> uint32 words (...) as the firmware's
    quatcompress.h (cflib ``compress_quaternion``): 2 bits index of the largest |component|
    (made positive), then the other three as sign bit + 9-bit magnitude scaled by 1/sqrt(2)."""
    from cflib.utils.encoding import compress_quaternion

    q = np.asarray(q, dtype=float)
    flat = q.reshape(-1, 4)
    out = np.fromiter((compress_quaternion(v) for v in flat), dtype=np.uint32, count=len(flat))
    return out.reshape(q.shape[:-1]) if q.ndim > 1 else out[0]


def quat_decompress(comp):
    """Inverse of :func:`quat_compress`: uint32 (...) -> quaternions [x, y, z, w] (..., 4).

    cflib's ``decompress_quaternion`` gives NaN (and a RuntimeWarning) as the largest component
    of a word no compression produces (the three 9-bit magnitudes' squares sum above 1, e.g.
    0xFFFFFFFF); such a word may arrive from any client (the mock decodes full-state setpoints),
    so that component is 0 here, never NaN."""
    from cflib.utils.encoding import decompress_quaternion

    c = np.asarray(comp, dtype=np.uint64)
    flat = c.reshape(-1)
    out = np.empty((flat.shape[0], 4))
    with np.errstate(invalid="ignore"):
        for n, word in enumerate(flat):
            out[n] = decompress_quaternion(int(word))
    np.nan_to_num(out, copy=False, nan=0.0)
    return out.reshape(*c.shape, 4)


# =============================== 10. link-layer helpers ======================================
# (tests in tests/test_frames_link.py)
def state_z_mm_to_m(v):
    """``stateEstimateZ.x/y/z`` [mm] or ``vx/vy/vz`` [mm/s] -> the float variable's unit [m, m/s],
    firmware world frame unchanged (the link delivers ``stateEstimate.*`` names)."""
    return np.asarray(v, dtype=float) / 1000.0


def state_z_acc_to_fw_g(v, includes_gravity: bool = False, g: float = _G_FW):
    """``stateEstimateZ.ax/ay`` (or ``az`` with ``includes_gravity``) [mm/s^2] -> the unit of
    ``stateEstimate.ax/ay/az`` [g, gravity removed], firmware world frame unchanged."""
    a = np.asarray(v, dtype=float) / 1000.0 / g
    return a - 1.0 if includes_gravity else a


def fw_world_acc_to_ned(acc_g, g: float = _G_FW):
    """``stateEstimate.ax/ay/az`` [g, world, gravity removed] (..., 3) -> NED kinematic
    acceleration [m/s^2] (≈ 0 at hover)."""
    return enu_to_ned(np.asarray(acc_g, dtype=float) * g)


def ned_yaw_to_enu(yaw_ned):
    """NED heading [rad] (+ clockwise from above) -> firmware ENU yaw [rad] (+ CCW)."""
    return -np.asarray(yaw_ned, dtype=float)


def ned_position_setpoint_to_cflib(pos_ned, yaw_ned):
    """NED position [m] and heading [rad] -> cflib ``send_position_setpoint(x, y, z, yaw_deg)``
    arguments (firmware world [m], ENU yaw [deg]) as a tuple of floats."""
    x, y, z = (float(c) for c in ned_to_enu(pos_ned))
    return x, y, z, float(rad2deg(ned_yaw_to_enu(yaw_ned)))


# =============================== 11. firmware-form controller inputs =========================
# (tests in tests/test_frames_fw.py)
#: Body FRD -> NED quaternion [x, y, z, w] (..., 4) -> ZYX Euler (roll, pitch, yaw) [rad]
quat_ned_to_euler = quat_to_euler


def ned_state_to_fw(pos, vel, quat, pqr, f_frd, g: float = 9.81):
    """Science-core state/sensors -> what the firmware's controllers read, as one (..., 15) array:
    ``state.position`` [m, ENU] 0:3, ``state.velocity`` [m/s, ENU] 3:6, ``state.attitude`` roll,
    legacy pitch, yaw [deg] 6:9, ``sensors.gyro`` [deg/s, FLU] 9:12, ``sensors.acc`` [g, FLU] 12:15.
    """
    rd, pd, yd = ned_to_fw_attitude(quat_ned_to_euler(quat))
    parts = [ned_to_enu(pos), ned_to_enu(vel), np.stack([rd, pd, yd], axis=-1),
             frd_to_gyro_fw(pqr), frd_to_acc_fw(f_frd, g)]
    shape = np.broadcast_shapes(*(p.shape[:-1] for p in parts))
    return np.concatenate([np.broadcast_to(p, shape + (3,)) for p in parts], axis=-1)


def ned_position_setpoint_to_fw(pos_ned, yaw_ned):
    """NED position [m] and heading [rad] -> firmware ``setpoint.position`` [m, ENU] (..., 3) and
    ``setpoint.attitude.yaw`` [deg, ENU] (...), as the position packet (type 7) fills them."""
    return ned_to_enu(pos_ned), rad2deg(ned_yaw_to_enu(yaw_ned))


def _ned_state_to_fw_rows_py(P, V, Q, W, A, g, out):  # pragma: no cover - compiled below
    """Row kernel of :func:`ned_state_to_fw` (same formulas; numba-compiled as
    :func:`ned_state_to_fw_rows`)."""
    r2d = 180.0 / np.pi
    for k in range(out.shape[0]):
        roll, pitch, yaw = quat_to_euler_scalar(Q[k, 0], Q[k, 1], Q[k, 2], Q[k, 3])
        out[k, 0] = P[k, 0]
        out[k, 1] = -P[k, 1]
        out[k, 2] = -P[k, 2]
        out[k, 3] = V[k, 0]
        out[k, 4] = -V[k, 1]
        out[k, 5] = -V[k, 2]
        out[k, 6] = roll * r2d
        out[k, 7] = pitch * r2d
        out[k, 8] = -yaw * r2d
        out[k, 9] = W[k, 0] * r2d
        out[k, 10] = -W[k, 1] * r2d
        out[k, 11] = -W[k, 2] * r2d
        out[k, 12] = A[k, 0] / g
        out[k, 13] = -A[k, 1] / g
        out[k, 14] = -A[k, 2] / g


try:  # numba fast path for the simulator's per-tick conversion (same formulas as above)
    import numba as _nb

    ned_state_to_fw_rows = _nb.njit(cache=True)(_ned_state_to_fw_rows_py)
except ImportError:  # pragma: no cover
    ned_state_to_fw_rows = _ned_state_to_fw_rows_py


# =============================== 12. state-estimate vector (offboard hot path) ================
#: multiply the 13 ``stateEstimate`` values (x, y, z, vx, vy, vz, ax, ay, az, qx, qy, qz, qw) in
#: firmware units by this to get NED position [m], velocity [m/s], kinematic acceleration
#: [m/s^2] and the body FRD -> NED quaternion: the conversions of sections 2, 3 and
#: :func:`fw_world_acc_to_ned` in one vector operation (one step per telemetry sample).
FW_STATE_TO_NED = np.r_[_FLIP, _FLIP, _FLIP * _G_FW, [1.0, -1.0, -1.0, 1.0]]


def fw_state_to_ned(values13):
    """``stateEstimate`` x..az, qx..qw (13,) in firmware units -> (13,) NED/FRD SI values
    (pos 0:3, vel 3:6, acc 6:9, quaternion 9:13), as the separate conversions give."""
    return np.asarray(values13, dtype=float) * FW_STATE_TO_NED


# motor-level log units (RPM deck, pm.vbatMV, thrust stand): cfindi/frames/motor_units.py
from cfindi.frames.motor_units import (  # noqa: E402,F401  (part of this module's API)
    grams_force_to_newton, mv_to_v, rad_s_to_rpm, rpm_to_rad_s,
)
