"""numba kernels of the plant (one implementation for 1 or N vehicles).

All kernels take flattened 2-D arrays: x (n, 17), u (n, 4), d (nd, 10), p (np_, NP) with
nd, np_ in {1, n} (row 0 is broadcast when the leading size is 1). The thin wrappers in
:mod:`cfindi.dynamics.plant` reshape any (..., k) input. Equations: docs/core-plant-sim.md.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from cfindi.dynamics.state import (
    P_DLIN, P_DROT, P_G, P_GYRO, P_I, P_IINV, P_IR, P_KF1, P_KF2, P_KM1, P_KM2, P_MASS, P_RX,
    P_RY, P_SPIN, P_TAU, P_WMAX, P_WMIN,
)

_JIT = dict(cache=True, fastmath=False, nogil=True)


@njit(**_JIT, inline="always")
def _rotmat(qx, qy, qz, qw, R):
    """Body->world rotation matrix of a unit quaternion [qx, qy, qz, qw] into R (3, 3)."""
    R[0, 0] = 1.0 - 2.0 * (qy * qy + qz * qz)
    R[0, 1] = 2.0 * (qx * qy - qz * qw)
    R[0, 2] = 2.0 * (qx * qz + qy * qw)
    R[1, 0] = 2.0 * (qx * qy + qz * qw)
    R[1, 1] = 1.0 - 2.0 * (qx * qx + qz * qz)
    R[1, 2] = 2.0 * (qy * qz - qx * qw)
    R[2, 0] = 2.0 * (qx * qz - qy * qw)
    R[2, 1] = 2.0 * (qy * qz + qx * qw)
    R[2, 2] = 1.0 - 2.0 * (qx * qx + qy * qy)


@njit(**_JIT)
def _prop_fm(x, w, wdot, p, out):
    """Propulsion force (body, out[0:3]) [N] and moment (body, out[3:6]) [N m] of one vehicle.

    w: rotor speeds [rad/s]; wdot: rotor accelerations [rad/s^2] (spin-up reaction torque).
    """
    kf1, kf2, km1, km2 = p[P_KF1], p[P_KF2], p[P_KM1], p[P_KM2]
    T = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    h = 0.0
    hdot = 0.0
    for i in range(4):
        wi = w[i]
        ti = kf1 * wi + kf2 * wi * wi
        qi = km1 * wi + km2 * wi * wi
        s = p[P_SPIN + i]
        T += ti
        # r x (0, 0, -t) = (-y t, x t, 0); drag torque on the body opposes the spin: -s*q*e_z
        mx -= p[P_RY + i] * ti
        my += p[P_RX + i] * ti
        mz -= s * qi
        h += s * wi
        hdot += s * wdot[i]
    if p[P_GYRO] != 0.0:
        ir = p[P_IR]
        # rotor angular momentum h_r = Ir*h e_z (body): moment -omega x h_r - dh_r/dt
        mx -= x[11] * ir * h
        my += x[10] * ir * h
        mz -= ir * hdot
    out[0] = 0.0
    out[1] = 0.0
    out[2] = -T
    out[3] = mx
    out[4] = my
    out[5] = mz


@njit(**_JIT)
def _deriv1(x, u, d, p, dx, R, fm, wdot, sf):
    """Time derivative dx of one state x under input u, disturbance d; sf <- specific force (body)."""
    qx, qy, qz, qw = x[6], x[7], x[8], x[9]
    _rotmat(qx, qy, qz, qw, R)
    tau = p[P_TAU]
    wmin, wmax = p[P_WMIN], p[P_WMAX]
    wsum = 0.0
    for i in range(4):
        uc = u[i]
        if uc < wmin:
            uc = wmin
        elif uc > wmax:
            uc = wmax
        wdot[i] = (uc - x[13 + i]) / tau
        dx[13 + i] = wdot[i]
        wsum += x[13 + i]
    _prop_fm(x, x[13:17], wdot, p, fm)
    # air-relative velocity in body frame, drag (eq 3.2 + rotor-proportional part)
    vax = x[3] - d[7]
    vay = x[4] - d[8]
    vaz = x[5] - d[9]
    fb0 = fm[0]
    fb1 = fm[1]
    fb2 = fm[2]
    for k in range(3):
        vb = R[0, k] * vax + R[1, k] * vay + R[2, k] * vaz
        c = p[P_DLIN + k] + p[P_DROT + k] * wsum
        if k == 0:
            fb0 -= c * vb
        elif k == 1:
            fb1 -= c * vb
        else:
            fb2 -= c * vb
    m = p[P_MASS] + d[6]
    g = p[P_G]
    # non-gravitational force in world frame / mass = specific force (world)
    fw0 = (R[0, 0] * fb0 + R[0, 1] * fb1 + R[0, 2] * fb2 + d[0]) / m
    fw1 = (R[1, 0] * fb0 + R[1, 1] * fb1 + R[1, 2] * fb2 + d[1]) / m
    fw2 = (R[2, 0] * fb0 + R[2, 1] * fb1 + R[2, 2] * fb2 + d[2]) / m
    ax, ay, az = fw0, fw1, fw2 + g
    pr, qr, rr = x[10], x[11], x[12]
    # Euler's equation: I wdot = M - w x I w
    I = p[P_I:P_I + 9]
    Ii = p[P_IINV:P_IINV + 9]
    h0 = I[0] * pr + I[1] * qr + I[2] * rr
    h1 = I[3] * pr + I[4] * qr + I[5] * rr
    h2 = I[6] * pr + I[7] * qr + I[8] * rr
    m0 = fm[3] + d[3] - (qr * h2 - rr * h1)
    m1 = fm[4] + d[4] - (rr * h0 - pr * h2)
    m2 = fm[5] + d[5] - (pr * h1 - qr * h0)
    if x[2] >= 0.0 and az >= 0.0:
        # resting on the floor (z_NED >= 0) and not lifting off: the ground reaction cancels
        # all motion (no bouncing); the step function projects the state onto the floor.
        ax = 0.0
        ay = 0.0
        az = 0.0
        m0 = 0.0
        m1 = 0.0
        m2 = 0.0
        dx[0] = 0.0
        dx[1] = 0.0
        dx[2] = 0.0
        for k in range(6, 13):
            dx[k] = 0.0
    else:
        dx[0] = x[3]
        dx[1] = x[4]
        dx[2] = x[5]
        # quaternion kinematics q_dot = 1/2 q (x) [omega, 0]
        dx[6] = 0.5 * (qw * pr + qy * rr - qz * qr)
        dx[7] = 0.5 * (qw * qr + qz * pr - qx * rr)
        dx[8] = 0.5 * (qw * rr + qx * qr - qy * pr)
        dx[9] = -0.5 * (qx * pr + qy * qr + qz * rr)
        dx[10] = Ii[0] * m0 + Ii[1] * m1 + Ii[2] * m2
        dx[11] = Ii[3] * m0 + Ii[4] * m1 + Ii[5] * m2
        dx[12] = Ii[6] * m0 + Ii[7] * m1 + Ii[8] * m2
    dx[3] = ax
    dx[4] = ay
    dx[5] = az
    # specific force in body frame: R^T (a - g e_z)
    s0, s1, s2 = ax, ay, az - g
    sf[0] = R[0, 0] * s0 + R[1, 0] * s1 + R[2, 0] * s2
    sf[1] = R[0, 1] * s0 + R[1, 1] * s1 + R[2, 1] * s2
    sf[2] = R[0, 2] * s0 + R[1, 2] * s1 + R[2, 2] * s2


@njit(**_JIT)
def _floor_project(x, p):
    """Keep the vehicle on or above z_NED = 0; when resting, zero motion and level the attitude."""
    if x[2] < 0.0:
        return
    x[2] = 0.0
    if x[5] > 0.0:
        x[5] = 0.0
    # resting if thrust cannot lift the vehicle: evaluated with the vertical thrust component
    T = 0.0
    for i in range(4):
        wi = x[13 + i]
        T += p[P_KF1] * wi + p[P_KF2] * wi * wi
    qx, qy, qz, qw = x[6], x[7], x[8], x[9]
    c22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    if T * c22 < p[P_MASS] * p[P_G] or c22 <= 0.0:
        for k in range(3, 6):
            x[k] = 0.0
        for k in range(10, 13):
            x[k] = 0.0
        yaw = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        x[6] = 0.0
        x[7] = 0.0
        x[8] = np.sin(0.5 * yaw)
        x[9] = np.cos(0.5 * yaw)


@njit(**_JIT)
def _rk4_1(x, u, d, p, dt, substeps, xo, sf, want_sf):
    """Advance one vehicle by dt with `substeps` RK4 steps; xo <- new state."""
    R = np.empty((3, 3))
    fm = np.empty(6)
    wd = np.empty(4)
    k1 = np.empty(17)
    k2 = np.empty(17)
    k3 = np.empty(17)
    k4 = np.empty(17)
    xt = np.empty(17)
    h = dt / substeps
    for k in range(17):
        xo[k] = x[k]
    for _ in range(substeps):
        _deriv1(xo, u, d, p, k1, R, fm, wd, sf)
        for k in range(17):
            xt[k] = xo[k] + 0.5 * h * k1[k]
        _deriv1(xt, u, d, p, k2, R, fm, wd, sf)
        for k in range(17):
            xt[k] = xo[k] + 0.5 * h * k2[k]
        _deriv1(xt, u, d, p, k3, R, fm, wd, sf)
        for k in range(17):
            xt[k] = xo[k] + h * k3[k]
        _deriv1(xt, u, d, p, k4, R, fm, wd, sf)
        for k in range(17):
            xo[k] += h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k])
        n = np.sqrt(xo[6] ** 2 + xo[7] ** 2 + xo[8] ** 2 + xo[9] ** 2)
        for k in range(6, 10):
            xo[k] /= n
        _floor_project(xo, p)
    if want_sf:
        _deriv1(xo, u, d, p, k1, R, fm, wd, sf)


@njit(**_JIT)
def step_kernel(x, u, d, p, dt, substeps, xo, sf, want_sf):
    """Serial batch RK4 step: x (n,17), u (n,4), d (1|n,10), p (1|n,NP) -> xo (n,17), sf (n,3)."""
    n = x.shape[0]
    dn = 1 if d.shape[0] > 1 else 0
    pn = 1 if p.shape[0] > 1 else 0
    sn = 1 if sf.shape[0] > 1 else 0
    for i in range(n):
        _rk4_1(x[i], u[i], d[i * dn], p[i * pn], dt, substeps, xo[i], sf[i * sn], want_sf)


@njit(**_JIT, parallel=True)
def step_kernel_par(x, u, d, p, dt, substeps, xo, sf, want_sf):
    """Parallel (prange) version of :func:`step_kernel` for large batches."""
    n = x.shape[0]
    dn = 1 if d.shape[0] > 1 else 0
    pn = 1 if p.shape[0] > 1 else 0
    sn = 1 if sf.shape[0] > 1 else 0
    for i in prange(n):
        _rk4_1(x[i], u[i], d[i * dn], p[i * pn], dt, substeps, xo[i], sf[i * sn], want_sf)


@njit(**_JIT)
def deriv_kernel(x, u, d, p, dx, sf):
    """Batch derivatives: dx (n,17) and body specific force sf (n,3)."""
    n = x.shape[0]
    dn = d.shape[0] > 1
    pn = p.shape[0] > 1
    R = np.empty((3, 3))
    fm = np.empty(6)
    wd = np.empty(4)
    for i in range(n):
        _deriv1(x[i], u[i], d[i if dn else 0], p[i if pn else 0], dx[i], R, fm, wd, sf[i])


@njit(**_JIT)
def fm_kernel(x, w, wdot, p, out):
    """Batch propulsion force and moment (body): out (n, 6)."""
    n = x.shape[0]
    pn = p.shape[0] > 1
    for i in range(n):
        _prop_fm(x[i], w[i], wdot[i], p[i if pn else 0], out[i])
