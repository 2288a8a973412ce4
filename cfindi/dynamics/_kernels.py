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
def _prop_fm(pr, qr, w0, w1, w2, w3, wd0, wd1, wd2, wd3, p):
    """Propulsion force/moment of one vehicle (body FRD): returns (Fz [N], Mx, My, Mz [N m]).

    pr, qr: body rates [rad/s] (gyroscopic moment); w*: rotor speeds [rad/s]; wd*: rotor
    accelerations [rad/s^2] (spin-up reaction torque). Fx = Fy = 0.
    """
    kf1, kf2, km1, km2 = p[P_KF1], p[P_KF2], p[P_KM1], p[P_KM2]
    t0 = kf1 * w0 + kf2 * w0 * w0
    t1 = kf1 * w1 + kf2 * w1 * w1
    t2 = kf1 * w2 + kf2 * w2 * w2
    t3 = kf1 * w3 + kf2 * w3 * w3
    q0 = km1 * w0 + km2 * w0 * w0
    q1 = km1 * w1 + km2 * w1 * w1
    q2 = km1 * w2 + km2 * w2 * w2
    q3 = km1 * w3 + km2 * w3 * w3
    s0, s1, s2, s3 = p[P_SPIN], p[P_SPIN + 1], p[P_SPIN + 2], p[P_SPIN + 3]
    # r_i x (0, 0, -t_i) = (-y_i t_i, x_i t_i, 0); drag torque on the body opposes the spin
    mx = -(p[P_RY] * t0 + p[P_RY + 1] * t1 + p[P_RY + 2] * t2 + p[P_RY + 3] * t3)
    my = p[P_RX] * t0 + p[P_RX + 1] * t1 + p[P_RX + 2] * t2 + p[P_RX + 3] * t3
    mz = -(s0 * q0 + s1 * q1 + s2 * q2 + s3 * q3)
    if p[P_GYRO] != 0.0:
        ir = p[P_IR]
        h = ir * (s0 * w0 + s1 * w1 + s2 * w2 + s3 * w3)
        # rotor angular momentum h e_z (body): moment -omega x h e_z - dh/dt e_z
        mx -= qr * h
        my += pr * h
        mz -= ir * (s0 * wd0 + s1 * wd1 + s2 * wd2 + s3 * wd3)
    return -(t0 + t1 + t2 + t3), mx, my, mz


@njit(**_JIT, forceinline=True)
def _deriv1(x, u, d, p, dx, sf):
    """Time derivative dx of one state x under input u, disturbance d; sf <- specific force (body)."""
    qx, qy, qz, qw = x[6], x[7], x[8], x[9]
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r01 = 2.0 * (qx * qy - qz * qw)
    r02 = 2.0 * (qx * qz + qy * qw)
    r10 = 2.0 * (qx * qy + qz * qw)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r12 = 2.0 * (qy * qz - qx * qw)
    r20 = 2.0 * (qx * qz - qy * qw)
    r21 = 2.0 * (qy * qz + qx * qw)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    itau = 1.0 / p[P_TAU]
    wmin, wmax = p[P_WMIN], p[P_WMAX]
    w0, w1, w2, w3 = x[13], x[14], x[15], x[16]
    wd0 = (min(max(u[0], wmin), wmax) - w0) * itau
    wd1 = (min(max(u[1], wmin), wmax) - w1) * itau
    wd2 = (min(max(u[2], wmin), wmax) - w2) * itau
    wd3 = (min(max(u[3], wmin), wmax) - w3) * itau
    if u[0] != u[0] or u[1] != u[1] or u[2] != u[2] or u[3] != u[3]:  # NaN input propagates
        wd0 = wd1 = wd2 = wd3 = np.nan
    pr, qr, rr = x[10], x[11], x[12]
    fz, mxp, myp, mzp = _prop_fm(pr, qr, w0, w1, w2, w3, wd0, wd1, wd2, wd3, p)
    wsum = w0 + w1 + w2 + w3
    # air-relative velocity in body frame and drag (eq 3.2 + rotor-proportional part)
    vax = x[3] - d[7]
    vay = x[4] - d[8]
    vaz = x[5] - d[9]
    fb0 = -(p[P_DLIN] + p[P_DROT] * wsum) * (r00 * vax + r10 * vay + r20 * vaz)
    fb1 = -(p[P_DLIN + 1] + p[P_DROT + 1] * wsum) * (r01 * vax + r11 * vay + r21 * vaz)
    fb2 = fz - (p[P_DLIN + 2] + p[P_DROT + 2] * wsum) * (r02 * vax + r12 * vay + r22 * vaz)
    im = 1.0 / (p[P_MASS] + d[6])
    g = p[P_G]
    # specific force (world) = non-gravitational force / mass
    ax = (r00 * fb0 + r01 * fb1 + r02 * fb2 + d[0]) * im
    ay = (r10 * fb0 + r11 * fb1 + r12 * fb2 + d[1]) * im
    az = (r20 * fb0 + r21 * fb1 + r22 * fb2 + d[2]) * im + g
    if x[2] >= 0.0 and az >= 0.0:
        # resting on the floor (z_NED >= 0) and not lifting off: the ground reaction cancels
        # all motion (no bouncing); the step function projects the state onto the floor.
        ax = ay = az = 0.0
        v0 = v1 = v2 = 0.0
        dq0 = dq1 = dq2 = dq3 = 0.0
        dp = dq = dr = 0.0
    else:
        v0, v1, v2 = x[3], x[4], x[5]
        # quaternion kinematics q_dot = 1/2 q (x) [omega, 0]
        dq0 = 0.5 * (qw * pr + qy * rr - qz * qr)
        dq1 = 0.5 * (qw * qr + qz * pr - qx * rr)
        dq2 = 0.5 * (qw * rr + qx * qr - qy * pr)
        dq3 = -0.5 * (qx * pr + qy * qr + qz * rr)
        # Euler's equation: I w_dot = M - w x I w
        h0 = p[P_I] * pr + p[P_I + 1] * qr + p[P_I + 2] * rr
        h1 = p[P_I + 3] * pr + p[P_I + 4] * qr + p[P_I + 5] * rr
        h2 = p[P_I + 6] * pr + p[P_I + 7] * qr + p[P_I + 8] * rr
        m0 = mxp + d[3] - (qr * h2 - rr * h1)
        m1 = myp + d[4] - (rr * h0 - pr * h2)
        m2 = mzp + d[5] - (pr * h1 - qr * h0)
        dp = p[P_IINV] * m0 + p[P_IINV + 1] * m1 + p[P_IINV + 2] * m2
        dq = p[P_IINV + 3] * m0 + p[P_IINV + 4] * m1 + p[P_IINV + 5] * m2
        dr = p[P_IINV + 6] * m0 + p[P_IINV + 7] * m1 + p[P_IINV + 8] * m2
    s2 = az - g
    # all loads are done: store (outputs may alias nothing we still read)
    dx[0] = v0
    dx[1] = v1
    dx[2] = v2
    dx[3] = ax
    dx[4] = ay
    dx[5] = az
    dx[6] = dq0
    dx[7] = dq1
    dx[8] = dq2
    dx[9] = dq3
    dx[10] = dp
    dx[11] = dq
    dx[12] = dr
    dx[13] = wd0
    dx[14] = wd1
    dx[15] = wd2
    dx[16] = wd3
    # specific force in body frame: R^T (a - g e_z)
    sf[0] = r00 * ax + r10 * ay + r20 * s2
    sf[1] = r01 * ax + r11 * ay + r21 * s2
    sf[2] = r02 * ax + r12 * ay + r22 * s2


@njit(**_JIT, forceinline=True)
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
def _rk4_range(x, u, d, p, dt, substeps, xo, sf, want_sf, i0, i1):
    """Advance vehicles i0..i1-1 by dt with `substeps` RK4 steps each; scratch allocated once.

    ``xo`` may be ``x`` (in place): each state is read once before it is overwritten.
    """
    k1 = np.empty(17)
    k2 = np.empty(17)
    k3 = np.empty(17)
    k4 = np.empty(17)
    xt = np.empty(17)
    h = dt / substeps
    dn = 1 if d.shape[0] > 1 else 0
    pn = 1 if p.shape[0] > 1 else 0
    sn = 1 if sf.shape[0] > 1 else 0
    for i in range(i0, i1):
        xi = x[i]
        ui = u[i]
        di = d[i * dn]
        pi = p[i * pn]
        xoi = xo[i]
        sfi = sf[i * sn]
        for k in range(17):
            xoi[k] = xi[k]
        for _ in range(substeps):
            _deriv1(xoi, ui, di, pi, k1, sfi)
            for k in range(17):
                xt[k] = xoi[k] + 0.5 * h * k1[k]
            _deriv1(xt, ui, di, pi, k2, sfi)
            for k in range(17):
                xt[k] = xoi[k] + 0.5 * h * k2[k]
            _deriv1(xt, ui, di, pi, k3, sfi)
            for k in range(17):
                xt[k] = xoi[k] + h * k3[k]
            _deriv1(xt, ui, di, pi, k4, sfi)
            for k in range(17):
                xoi[k] += h / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k])
            nq = np.sqrt(xoi[6] ** 2 + xoi[7] ** 2 + xoi[8] ** 2 + xoi[9] ** 2)
            for k in range(6, 10):
                xoi[k] /= nq
            _floor_project(xoi, pi)
        if want_sf:
            _deriv1(xoi, ui, di, pi, k1, sfi)


@njit(**_JIT)
def step_kernel(x, u, d, p, dt, substeps, xo, sf, want_sf):
    """Serial batch RK4 step: x (n,17), u (n,4), d (1|n,10), p (1|n,NP) -> xo (n,17), sf (n,3)."""
    _rk4_range(x, u, d, p, dt, substeps, xo, sf, want_sf, 0, x.shape[0])


@njit(**_JIT, parallel=True)
def step_kernel_par(x, u, d, p, dt, substeps, xo, sf, want_sf):
    """Parallel version of :func:`step_kernel`: the batch is split into chunks (prange)."""
    n = x.shape[0]
    nchunk = 64
    size = (n + nchunk - 1) // nchunk
    for c in prange(nchunk):
        i0 = c * size
        i1 = min(n, i0 + size)
        if i0 < i1:
            _rk4_range(x, u, d, p, dt, substeps, xo, sf, want_sf, i0, i1)


@njit(**_JIT)
def deriv_kernel(x, u, d, p, dx, sf):
    """Batch derivatives: dx (n,17) and body specific force sf (n,3)."""
    n = x.shape[0]
    dn = 1 if d.shape[0] > 1 else 0
    pn = 1 if p.shape[0] > 1 else 0
    for i in range(n):
        _deriv1(x[i], u[i], d[i * dn], p[i * pn], dx[i], sf[i])


@njit(**_JIT)
def fm_kernel(x, w, wdot, p, out):
    """Batch propulsion force and moment (body): out (n, 6) = (0, 0, Fz, Mx, My, Mz)."""
    n = x.shape[0]
    pn = 1 if p.shape[0] > 1 else 0
    for i in range(n):
        wi = w[i]
        di = wdot[i]
        fz, mx, my, mz = _prop_fm(x[i, 10], x[i, 11], wi[0], wi[1], wi[2], wi[3], di[0], di[1],
                                  di[2], di[3], p[i * pn])
        out[i, 0] = 0.0
        out[i, 1] = 0.0
        out[i, 2] = fz
        out[i, 3] = mx
        out[i, 4] = my
        out[i, 5] = mz
