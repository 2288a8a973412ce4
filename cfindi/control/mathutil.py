"""Small numba kernels shared by the INDI loops: Euler angles, rotation, 3x3 Moore-Penrose inverse,
4x4 linear solve. All scalar/1-D so they inline into the per-vehicle controller kernels.

Conventions: quaternion [qx, qy, qz, qw] body FRD -> world NED; Euler ZYX (ψ, θ, φ), the
thesis' rotation sequence (eq 2.29): M_OB = Rz(ψ) Ry(θ) Rx(φ).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from cfindi.dynamics.rotations import quat_to_euler_scalar as quat_to_euler  # noqa: F401 - kernels' name

_J = dict(cache=True, fastmath=False)


@nb.njit(**_J, inline="always")
def wrap_pi(a: float) -> float:
    """Angle wrapped to [-π, π) [rad]."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(**_J)
def euler_rotmat(phi: float, theta: float, psi: float, R: np.ndarray) -> None:
    """M_OB (body -> NED) of eq 2.29 into R (3, 3)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    R[0, 0] = ct * cp
    R[0, 1] = cp * st * sf - sp * cf
    R[0, 2] = cp * st * cf + sp * sf
    R[1, 0] = ct * sp
    R[1, 1] = sp * st * sf + cp * cf
    R[1, 2] = sp * st * cf - cp * sf
    R[2, 0] = -st
    R[2, 1] = ct * sf
    R[2, 2] = ct * cf


@nb.njit(**_J, inline="always")
def quat_rotate(qx: float, qy: float, qz: float, qw: float, v: np.ndarray, out: np.ndarray) -> None:
    """out = R(q) v (body -> world) for a unit quaternion."""
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r01 = 2.0 * (qx * qy - qz * qw)
    r02 = 2.0 * (qx * qz + qy * qw)
    r10 = 2.0 * (qx * qy + qz * qw)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r12 = 2.0 * (qy * qz - qx * qw)
    r20 = 2.0 * (qx * qz - qy * qw)
    r21 = 2.0 * (qy * qz + qx * qw)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    a, b, c = v[0], v[1], v[2]
    out[0] = r00 * a + r01 * b + r02 * c
    out[1] = r10 * a + r11 * b + r12 * c
    out[2] = r20 * a + r21 * b + r22 * c


@nb.njit(**_J, inline="always")
def pinv3(G: np.ndarray, out: np.ndarray, rcond: float, wk: np.ndarray) -> int:
    """Moore-Penrose pseudo-inverse of a 3x3 matrix into ``out``; returns the numerical rank.

    One-sided (Hestenes) Jacobi SVD: right rotations V orthogonalise the columns of G V = U Σ,
    then G⁺ = Σ_i v_i u_iᵀ / σ_i over σ_i > rcond·σ_max (rank-deficient G, e.g. zero thrust, is
    handled; accuracy ~ cond(G)·eps, no squaring of the condition number). ``wk``: scratch
    of at least 24 floats (no allocation in the hot loop). Fast path: for a well-conditioned G
    (|det G| > 1e-9·‖G‖_F³) the pseudo-inverse is the inverse, computed from the adjugate.
    """
    c00 = G[1, 1] * G[2, 2] - G[1, 2] * G[2, 1]
    c01 = G[1, 2] * G[2, 0] - G[1, 0] * G[2, 2]
    c02 = G[1, 0] * G[2, 1] - G[1, 1] * G[2, 0]
    det = G[0, 0] * c00 + G[0, 1] * c01 + G[0, 2] * c02
    fro2 = 0.0
    for i in range(3):
        for j in range(3):
            fro2 += G[i, j] * G[i, j]
    if abs(det) > 1e-9 * fro2 * math.sqrt(fro2):
        inv = 1.0 / det
        out[0, 0] = c00 * inv
        out[1, 0] = c01 * inv
        out[2, 0] = c02 * inv
        out[0, 1] = (G[0, 2] * G[2, 1] - G[0, 1] * G[2, 2]) * inv
        out[1, 1] = (G[0, 0] * G[2, 2] - G[0, 2] * G[2, 0]) * inv
        out[2, 1] = (G[0, 1] * G[2, 0] - G[0, 0] * G[2, 1]) * inv
        out[0, 2] = (G[0, 1] * G[1, 2] - G[0, 2] * G[1, 1]) * inv
        out[1, 2] = (G[0, 2] * G[1, 0] - G[0, 0] * G[1, 2]) * inv
        out[2, 2] = (G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]) * inv
        return 3
    A = wk[0:9].reshape((3, 3))
    V = wk[9:18].reshape((3, 3))
    for i in range(3):
        for j in range(3):
            A[i, j] = G[i, j]
            V[i, j] = 1.0 if i == j else 0.0
    for _ in range(40):
        rotated = False
        for p, q in ((0, 1), (0, 2), (1, 2)):
            a = A[0, p] * A[0, p] + A[1, p] * A[1, p] + A[2, p] * A[2, p]
            b = A[0, q] * A[0, q] + A[1, q] * A[1, q] + A[2, q] * A[2, q]
            g = A[0, p] * A[0, q] + A[1, p] * A[1, q] + A[2, p] * A[2, q]
            if g == 0.0 or abs(g) <= 1e-15 * math.sqrt(a * b):
                continue
            rotated = True
            z = (b - a) / (2.0 * g)
            t = (1.0 if z >= 0.0 else -1.0) / (abs(z) + math.sqrt(1.0 + z * z))
            c = 1.0 / math.sqrt(1.0 + t * t)
            s = c * t
            for k in range(3):
                akp, akq = A[k, p], A[k, q]
                A[k, p] = c * akp - s * akq
                A[k, q] = s * akp + c * akq
                vkp, vkq = V[k, p], V[k, q]
                V[k, p] = c * vkp - s * vkq
                V[k, q] = s * vkp + c * vkq
        if not rotated:
            break
    sig = wk[18:21]
    for i in range(3):
        sig[i] = math.sqrt(A[0, i] * A[0, i] + A[1, i] * A[1, i] + A[2, i] * A[2, i])
    smax = max(sig[0], sig[1], sig[2])
    inv2 = wk[21:24]
    inv2[:] = 0.0
    rank = 0
    for i in range(3):
        if smax > 0.0 and sig[i] > rcond * smax:
            inv2[i] = 1.0 / (sig[i] * sig[i])
            rank += 1
    for i in range(3):
        for j in range(3):
            out[i, j] = (V[i, 0] * A[j, 0] * inv2[0] + V[i, 1] * A[j, 1] * inv2[1]
                         + V[i, 2] * A[j, 2] * inv2[2])
    return rank


@nb.njit(**_J, inline="always")
def solve4(M: np.ndarray, b: np.ndarray, x: np.ndarray) -> bool:
    """Solve M x = b (4x4) by Gaussian elimination with partial pivoting; False if singular.

    M and b are overwritten.
    """
    n = 4
    for k in range(n):
        piv = k
        big = abs(M[k, k])
        for i in range(k + 1, n):
            if abs(M[i, k]) > big:
                big = abs(M[i, k])
                piv = i
        if big == 0.0 or not math.isfinite(big):
            return False
        if piv != k:
            for j in range(n):
                M[k, j], M[piv, j] = M[piv, j], M[k, j]
            b[k], b[piv] = b[piv], b[k]
        for i in range(k + 1, n):
            f = M[i, k] / M[k, k]
            for j in range(k, n):
                M[i, j] -= f * M[k, j]
            b[i] -= f * b[k]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= M[i, j] * x[j]
        x[i] = s / M[i, i]
    return True
