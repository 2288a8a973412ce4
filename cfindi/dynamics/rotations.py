"""Quaternion / rotation helpers in the science frames (NED world, FRD body), batched numpy.

Quaternions are [qx, qy, qz, qw] (scipy order), rotating body -> world. Euler angles are the
aerospace ZYX sequence (yaw psi, pitch theta, roll phi), as in thesis eq 2.29.
"""
from __future__ import annotations

import numba as nb
import numpy as np


def quat_to_rotmat(q: np.ndarray) -> np.ndarray:
    """Body->world rotation matrices (..., 3, 3) of unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def _quat_to_euler(qx, qy, qz, qw):
    """(roll φ, pitch θ, yaw ψ) [rad] of body->world quaternions (ZYX, θ clipped at ±90°).

    The one implementation of quaternion -> Euler, in numpy ufuncs so that it runs batched on
    arrays (:func:`quat_to_euler`, no compile) and scalar inside numba kernels
    (:func:`quat_to_euler_scalar`).
    """
    phi = np.arctan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    theta = np.arcsin(np.minimum(1.0, np.maximum(-1.0, 2.0 * (qw * qy - qz * qx))))
    psi = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return phi, theta, psi


#: scalar form for numba kernels (inlined); Python code calls :func:`quat_to_euler`
quat_to_euler_scalar = nb.njit(cache=True, inline="always")(_quat_to_euler)


def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (..., 3) = (roll, pitch, yaw) [rad] of quaternions (..., 4)."""
    q = np.asarray(q, dtype=float)
    return np.stack(_quat_to_euler(q[..., 0], q[..., 1], q[..., 2], q[..., 3]), axis=-1)


def euler_to_quat(euler: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) of ZYX Euler angles (..., 3) = (roll, pitch, yaw) [rad]."""
    e = np.asarray(euler, dtype=float)
    cr, sr = np.cos(e[..., 0] / 2), np.sin(e[..., 0] / 2)
    cp, sp = np.cos(e[..., 1] / 2), np.sin(e[..., 1] / 2)
    cy, sy = np.cos(e[..., 2] / 2), np.sin(e[..., 2] / 2)
    return np.stack([sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy,
                     cr * cp * cy + sr * sp * sy], axis=-1)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a (x) b of [x, y, z, w] quaternions (broadcasting)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (inverse of a unit quaternion)."""
    q = np.array(q, dtype=float)
    q[..., :3] *= -1.0
    return q


def rotvec_to_quat(v: np.ndarray) -> np.ndarray:
    """Quaternion of rotation vector ``v`` (..., 3) [rad] (axis * angle)."""
    v = np.asarray(v, dtype=float)
    ang = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * ang
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(ang > 1e-12, np.sin(half) / np.where(ang > 0, ang, 1.0), 0.5)
    return np.concatenate([v * k, np.cos(half)], axis=-1)


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate body vectors ``v`` (..., 3) to the world frame with quaternions ``q``."""
    return np.einsum("...ij,...j->...i", quat_to_rotmat(q), np.asarray(v, dtype=float))


def tilt_angle(q: np.ndarray) -> np.ndarray:
    """Angle [rad] between body z and world z (0 = level) of quaternions (..., 4)."""
    q = np.asarray(q, dtype=float)
    c22 = 1 - 2 * (q[..., 0] ** 2 + q[..., 1] ** 2)
    return np.arccos(np.clip(c22, -1.0, 1.0))
