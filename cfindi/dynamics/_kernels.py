"""numba kernels of the plant (one implementation for 1 or N vehicles).

All kernels take flattened 2-D arrays: x (n, 17), u (n, 4), d (nd, 10), p (np_, NP) with
nd, np_ in {1, n} (row 0 is broadcast when the leading size is 1). The thin wrappers in
:mod:`cfindi.dynamics.plant` reshape any (..., k) input. Equations: docs/core-plant-sim.md.

Layout for speed: vehicles are processed in blocks of up to ``LANES`` in a structure-of-arrays
scratch ``S`` (flat, element (row, lane) at row * LANES + lane: every offset a compile-time
constant, so LLVM can prove the lanes independent and vectorise the per-lane loops)
are simple unit-stride loops (measured about 2x faster per vehicle than the previous
one-vehicle-at-a-time kernel, docs/core-plant-sim.md). A single vehicle is a block of one lane.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from cfindi.dynamics.state import (
    NDIST, NP, NX, P_DLIN, P_DROT, P_G, P_GYRO, P_I, P_IINV, P_IR, P_KF1, P_KF2, P_KM1, P_KM2,
    P_MASS, P_RX, P_RY, P_SPIN, P_TAU, P_WMAX, P_WMIN,
)

# error_model="numpy": a float division by zero gives inf/NaN (reported by the simulator as a
# NaN exit status) instead of raising; without the per-division Python check LLVM vectorises
# the per-lane loops (AVX2/AVX-512), same IEEE results lane by lane.
_JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")

LANES = 8
# scratch rows
R_X = 0                 # state at the start of the step (17)
R_XT = R_X + NX         # stage state (17)
R_KD = R_XT + NX        # derivative of the stage state (17)
R_ACC = R_KD + NX       # RK4 accumulator k1 + 2 k2 + 2 k3 (17)
R_SF = R_ACC + NX       # specific force, body (3)
R_U = R_SF + 3          # rotor-speed command (4)
R_D = R_U + 4           # disturbance (10)
R_P = R_D + NDIST       # parameters (NP)
N_ROWS = R_P + NP


@njit(**_JIT, inline="always")
def _prop_fm(pr, qr, w0, w1, w2, w3, wd0, wd1, wd2, wd3, p, ps, pj):
    """Propulsion force/moment of one vehicle (body FRD): returns (Fz [N], Mx, My, Mz [N m]).

    pr, qr: body rates [rad/s] (gyroscopic moment); w*: rotor speeds [rad/s]; wd*: rotor
    accelerations [rad/s^2] (spin-up reaction torque); parameters p[k * ps + pj] (k = P_*
    index; p is 1-D: the kernels' flat scratch, or transposed packed parameters).
    Fx = Fy = 0.
    """
    kf1, kf2, km1, km2 = p[(P_KF1) * ps + pj], p[(P_KF2) * ps + pj], p[(P_KM1) * ps + pj], p[(P_KM2) * ps + pj]
    t0 = kf1 * w0 + kf2 * w0 * w0
    t1 = kf1 * w1 + kf2 * w1 * w1
    t2 = kf1 * w2 + kf2 * w2 * w2
    t3 = kf1 * w3 + kf2 * w3 * w3
    q0 = km1 * w0 + km2 * w0 * w0
    q1 = km1 * w1 + km2 * w1 * w1
    q2 = km1 * w2 + km2 * w2 * w2
    q3 = km1 * w3 + km2 * w3 * w3
    s0, s1, s2, s3 = p[(P_SPIN) * ps + pj], p[(P_SPIN + 1) * ps + pj], p[(P_SPIN + 2) * ps + pj], p[(P_SPIN + 3) * ps + pj]
    # r_i x (0, 0, -t_i) = (-y_i t_i, x_i t_i, 0); drag torque on the body opposes the spin
    mx = -(p[(P_RY) * ps + pj] * t0 + p[(P_RY + 1) * ps + pj] * t1 + p[(P_RY + 2) * ps + pj] * t2 + p[(P_RY + 3) * ps + pj] * t3)
    my = p[(P_RX) * ps + pj] * t0 + p[(P_RX + 1) * ps + pj] * t1 + p[(P_RX + 2) * ps + pj] * t2 + p[(P_RX + 3) * ps + pj] * t3
    mz = -(s0 * q0 + s1 * q1 + s2 * q2 + s3 * q3)
    # rotor angular momentum h e_z (body): moment -omega x h e_z - dh/dt e_z (if P_GYRO = 1)
    ir = p[(P_IR) * ps + pj] * p[(P_GYRO) * ps + pj]
    h = ir * (s0 * w0 + s1 * w1 + s2 * w2 + s3 * w3)
    mx -= qr * h
    my += pr * h
    mz -= ir * (s0 * wd0 + s1 * wd1 + s2 * wd2 + s3 * wd3)
    return -(t0 + t1 + t2 + t3), mx, my, mz


@njit(**_JIT)
def _deriv_block(S, nl):
    """S[R_KD] <- d/dt S[R_XT] and S[R_SF] <- body specific force, for lanes 0..nl-1."""
    for j in range(nl):
        qx = S[(R_XT + 6) * LANES + j]
        qy = S[(R_XT + 7) * LANES + j]
        qz = S[(R_XT + 8) * LANES + j]
        qw = S[(R_XT + 9) * LANES + j]
        r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
        r01 = 2.0 * (qx * qy - qz * qw)
        r02 = 2.0 * (qx * qz + qy * qw)
        r10 = 2.0 * (qx * qy + qz * qw)
        r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
        r12 = 2.0 * (qy * qz - qx * qw)
        r20 = 2.0 * (qx * qz - qy * qw)
        r21 = 2.0 * (qy * qz + qx * qw)
        r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
        itau = 1.0 / S[(R_P + P_TAU) * LANES + j]
        wmin = S[(R_P + P_WMIN) * LANES + j]
        wmax = S[(R_P + P_WMAX) * LANES + j]
        w0 = S[(R_XT + 13) * LANES + j]
        w1 = S[(R_XT + 14) * LANES + j]
        w2 = S[(R_XT + 15) * LANES + j]
        w3 = S[(R_XT + 16) * LANES + j]
        u0 = S[(R_U) * LANES + j]
        u1 = S[(R_U + 1) * LANES + j]
        u2 = S[(R_U + 2) * LANES + j]
        u3 = S[(R_U + 3) * LANES + j]
        # clip to [wmin, wmax]; a NaN command stays NaN (the simulator reports it)
        wd0 = ((wmax if u0 > wmax else (wmin if u0 < wmin else u0)) - w0) * itau
        wd1 = ((wmax if u1 > wmax else (wmin if u1 < wmin else u1)) - w1) * itau
        wd2 = ((wmax if u2 > wmax else (wmin if u2 < wmin else u2)) - w2) * itau
        wd3 = ((wmax if u3 > wmax else (wmin if u3 < wmin else u3)) - w3) * itau
        pr = S[(R_XT + 10) * LANES + j]
        qr = S[(R_XT + 11) * LANES + j]
        rr = S[(R_XT + 12) * LANES + j]
        fz, mxp, myp, mzp = _prop_fm(pr, qr, w0, w1, w2, w3, wd0, wd1, wd2, wd3, S, LANES, R_P * LANES + j)
        wsum = w0 + w1 + w2 + w3
        # air-relative velocity in body frame and drag (eq 3.2 + rotor-proportional part)
        vx = S[(R_XT + 3) * LANES + j]
        vy = S[(R_XT + 4) * LANES + j]
        vz = S[(R_XT + 5) * LANES + j]
        vax = vx - S[(R_D + 7) * LANES + j]
        vay = vy - S[(R_D + 8) * LANES + j]
        vaz = vz - S[(R_D + 9) * LANES + j]
        fb0 = -(S[(R_P + P_DLIN) * LANES + j] + S[(R_P + P_DROT) * LANES + j] * wsum) * (r00 * vax + r10 * vay + r20 * vaz)
        fb1 = -(S[(R_P + P_DLIN + 1) * LANES + j] + S[(R_P + P_DROT + 1) * LANES + j] * wsum) * (r01 * vax + r11 * vay + r21 * vaz)
        fb2 = fz - (S[(R_P + P_DLIN + 2) * LANES + j] + S[(R_P + P_DROT + 2) * LANES + j] * wsum) * (r02 * vax + r12 * vay + r22 * vaz)
        im = 1.0 / (S[(R_P + P_MASS) * LANES + j] + S[(R_D + 6) * LANES + j])
        g = S[(R_P + P_G) * LANES + j]
        # specific force (world) = non-gravitational force / mass
        ax = (r00 * fb0 + r01 * fb1 + r02 * fb2 + S[(R_D) * LANES + j]) * im
        ay = (r10 * fb0 + r11 * fb1 + r12 * fb2 + S[(R_D + 1) * LANES + j]) * im
        az = (r20 * fb0 + r21 * fb1 + r22 * fb2 + S[(R_D + 2) * LANES + j]) * im + g
        # resting on the floor (z_NED >= 0) and not lifting off: the ground reaction cancels all
        # motion (no bouncing); the step projects the state onto the floor. Branch-free select.
        free = 0.0 if (S[(R_XT + 2) * LANES + j] >= 0.0 and az >= 0.0) else 1.0
        ax = ax * free
        ay = ay * free
        az = az * free
        # Euler's equation: I w_dot = M - w x I w
        h0 = S[(R_P + P_I) * LANES + j] * pr + S[(R_P + P_I + 1) * LANES + j] * qr + S[(R_P + P_I + 2) * LANES + j] * rr
        h1 = S[(R_P + P_I + 3) * LANES + j] * pr + S[(R_P + P_I + 4) * LANES + j] * qr + S[(R_P + P_I + 5) * LANES + j] * rr
        h2 = S[(R_P + P_I + 6) * LANES + j] * pr + S[(R_P + P_I + 7) * LANES + j] * qr + S[(R_P + P_I + 8) * LANES + j] * rr
        m0 = mxp + S[(R_D + 3) * LANES + j] - (qr * h2 - rr * h1)
        m1 = myp + S[(R_D + 4) * LANES + j] - (rr * h0 - pr * h2)
        m2 = mzp + S[(R_D + 5) * LANES + j] - (pr * h1 - qr * h0)
        S[(R_KD) * LANES + j] = vx * free
        S[(R_KD + 1) * LANES + j] = vy * free
        S[(R_KD + 2) * LANES + j] = vz * free
        S[(R_KD + 3) * LANES + j] = ax
        S[(R_KD + 4) * LANES + j] = ay
        S[(R_KD + 5) * LANES + j] = az
        # quaternion kinematics q_dot = 1/2 q (x) [omega, 0]
        S[(R_KD + 6) * LANES + j] = 0.5 * (qw * pr + qy * rr - qz * qr) * free
        S[(R_KD + 7) * LANES + j] = 0.5 * (qw * qr + qz * pr - qx * rr) * free
        S[(R_KD + 8) * LANES + j] = 0.5 * (qw * rr + qx * qr - qy * pr) * free
        S[(R_KD + 9) * LANES + j] = -0.5 * (qx * pr + qy * qr + qz * rr) * free
        S[(R_KD + 10) * LANES + j] = (S[(R_P + P_IINV) * LANES + j] * m0 + S[(R_P + P_IINV + 1) * LANES + j] * m1
                           + S[(R_P + P_IINV + 2) * LANES + j] * m2) * free
        S[(R_KD + 11) * LANES + j] = (S[(R_P + P_IINV + 3) * LANES + j] * m0 + S[(R_P + P_IINV + 4) * LANES + j] * m1
                           + S[(R_P + P_IINV + 5) * LANES + j] * m2) * free
        S[(R_KD + 12) * LANES + j] = (S[(R_P + P_IINV + 6) * LANES + j] * m0 + S[(R_P + P_IINV + 7) * LANES + j] * m1
                           + S[(R_P + P_IINV + 8) * LANES + j] * m2) * free
        S[(R_KD + 13) * LANES + j] = wd0
        S[(R_KD + 14) * LANES + j] = wd1
        S[(R_KD + 15) * LANES + j] = wd2
        S[(R_KD + 16) * LANES + j] = wd3
        # specific force in body frame: R^T (a - g e_z)
        s2 = az - g
        S[(R_SF) * LANES + j] = r00 * ax + r10 * ay + r20 * s2
        S[(R_SF + 1) * LANES + j] = r01 * ax + r11 * ay + r21 * s2
        S[(R_SF + 2) * LANES + j] = r02 * ax + r12 * ay + r22 * s2


@njit(**_JIT)
def _floor_project_lane(S, j):
    """Keep lane j on or above z_NED = 0; when resting, zero motion and level the attitude."""
    if S[(R_X + 2) * LANES + j] < 0.0:
        return
    S[(R_X + 2) * LANES + j] = 0.0
    if S[(R_X + 5) * LANES + j] > 0.0:
        S[(R_X + 5) * LANES + j] = 0.0
    # resting if the vertical thrust component cannot lift the vehicle (+ extra mass)
    T = 0.0
    for i in range(4):
        wi = S[(R_X + 13 + i) * LANES + j]
        T += S[(R_P + P_KF1) * LANES + j] * wi + S[(R_P + P_KF2) * LANES + j] * wi * wi
    qx, qy, qz, qw = S[(R_X + 6) * LANES + j], S[(R_X + 7) * LANES + j], S[(R_X + 8) * LANES + j], S[(R_X + 9) * LANES + j]
    c22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    if T * c22 < (S[(R_P + P_MASS) * LANES + j] + S[(R_D + 6) * LANES + j]) * S[(R_P + P_G) * LANES + j] or c22 <= 0.0:
        for k in range(3, 6):
            S[(R_X + k) * LANES + j] = 0.0
        for k in range(10, 13):
            S[(R_X + k) * LANES + j] = 0.0
        yaw = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        S[(R_X + 6) * LANES + j] = 0.0
        S[(R_X + 7) * LANES + j] = 0.0
        S[(R_X + 8) * LANES + j] = np.sin(0.5 * yaw)
        S[(R_X + 9) * LANES + j] = np.cos(0.5 * yaw)


@njit(**_JIT)
def _gather(S, x, u, d, p, i0, nb, rows_p):
    """Load vehicles i0..i0+nb-1 into lanes 0..nb-1."""
    dn = 1 if d.shape[0] > 1 else 0
    pn = 1 if p.shape[0] > 1 else 0
    for j in range(nb):
        i = i0 + j
        for k in range(NX):
            S[(R_X + k) * LANES + j] = x[i, k]
        for k in range(4):
            S[(R_U + k) * LANES + j] = u[i, k]
        for k in range(NDIST):
            S[(R_D + k) * LANES + j] = d[i * dn, k]
        if rows_p:
            for k in range(NP):
                S[(R_P + k) * LANES + j] = p[i * pn, k]


@njit(**_JIT)
def _rk4_block(S, nl, h, substeps, want_sf):
    """Advance lanes 0..nl-1 of S[R_X] by substeps RK4 steps of h (input/disturbance held)."""
    for _ in range(substeps):
        for k in range(NX):
            for j in range(nl):
                S[(R_XT + k) * LANES + j] = S[(R_X + k) * LANES + j]
        _deriv_block(S, nl)
        for k in range(NX):
            for j in range(nl):
                S[(R_ACC + k) * LANES + j] = S[(R_KD + k) * LANES + j]
                S[(R_XT + k) * LANES + j] = S[(R_X + k) * LANES + j] + 0.5 * h * S[(R_KD + k) * LANES + j]
        _deriv_block(S, nl)
        for k in range(NX):
            for j in range(nl):
                S[(R_ACC + k) * LANES + j] += 2.0 * S[(R_KD + k) * LANES + j]
                S[(R_XT + k) * LANES + j] = S[(R_X + k) * LANES + j] + 0.5 * h * S[(R_KD + k) * LANES + j]
        _deriv_block(S, nl)
        for k in range(NX):
            for j in range(nl):
                S[(R_ACC + k) * LANES + j] += 2.0 * S[(R_KD + k) * LANES + j]
                S[(R_XT + k) * LANES + j] = S[(R_X + k) * LANES + j] + h * S[(R_KD + k) * LANES + j]
        _deriv_block(S, nl)
        for k in range(NX):
            for j in range(nl):
                S[(R_X + k) * LANES + j] += h / 6.0 * (S[(R_ACC + k) * LANES + j] + S[(R_KD + k) * LANES + j])
        for j in range(nl):
            nq = np.sqrt(S[(R_X + 6) * LANES + j] ** 2 + S[(R_X + 7) * LANES + j] ** 2 + S[(R_X + 8) * LANES + j] ** 2
                         + S[(R_X + 9) * LANES + j] ** 2)
            for k in range(6, 10):
                S[(R_X + k) * LANES + j] /= nq
        for j in range(nl):
            if S[(R_X + 2) * LANES + j] >= 0.0:
                _floor_project_lane(S, j)
    if want_sf:
        for k in range(NX):
            for j in range(nl):
                S[(R_XT + k) * LANES + j] = S[(R_X + k) * LANES + j]
        _deriv_block(S, nl)


@njit(**_JIT)
def _rk4_range(x, u, d, p, dt, substeps, xo, sf, want_sf, i0, i1):
    """Advance vehicles i0..i1-1 by dt with ``substeps`` RK4 steps each -> xo, sf (if want_sf).

    ``xo`` may be ``x`` (in place): a block is read completely before it is written.
    """
    S = np.zeros(N_ROWS * LANES)
    h = dt / substeps
    shared_p = p.shape[0] == 1
    if shared_p:
        for k in range(NP):
            for j in range(LANES):
                S[(R_P + k) * LANES + j] = p[0, k]
    sn = 1 if sf.shape[0] > 1 else 0
    for b0 in range(i0, i1, LANES):
        nb = min(LANES, i1 - b0)
        _gather(S, x, u, d, p, b0, nb, not shared_p)
        _rk4_block(S, nb, h, substeps, want_sf)
        for j in range(nb):
            for k in range(NX):
                xo[b0 + j, k] = S[(R_X + k) * LANES + j]
            if want_sf:
                for k in range(3):
                    sf[(b0 + j) * sn, k] = S[(R_SF + k) * LANES + j]


@njit(**_JIT)
def step_kernel(x, u, d, p, dt, substeps, xo, sf, want_sf):
    """Serial batch RK4 step: x (n,17), u (n,4), d (1|n,10), p (1|n,NP) -> xo (n,17), sf (n,3)."""
    _rk4_range(x, u, d, p, dt, substeps, xo, sf, want_sf, 0, x.shape[0])


@njit(**_JIT, parallel=True)
def step_kernel_par(x, u, d, p, dt, substeps, xo, sf, want_sf):
    """Parallel version of :func:`step_kernel`: the batch is split into chunks (prange)."""
    n = x.shape[0]
    nchunk = 64
    size = ((n + nchunk - 1) // nchunk + LANES - 1) // LANES * LANES
    for c in prange(nchunk):
        i0 = c * size
        i1 = min(n, i0 + size)
        if i0 < i1:
            _rk4_range(x, u, d, p, dt, substeps, xo, sf, want_sf, i0, i1)


@njit(**_JIT)
def deriv_kernel(x, u, d, p, dx, sf):
    """Batch derivatives: dx (n,17) and body specific force sf (n,3) (no floor projection)."""
    n = x.shape[0]
    S = np.zeros(N_ROWS * LANES)
    for b0 in range(0, n, LANES):
        nb = min(LANES, n - b0)
        _gather(S, x, u, d, p, b0, nb, True)
        for k in range(NX):
            for j in range(nb):
                S[(R_XT + k) * LANES + j] = S[(R_X + k) * LANES + j]
        _deriv_block(S, nb)
        for j in range(nb):
            for k in range(NX):
                dx[b0 + j, k] = S[(R_KD + k) * LANES + j]
            for k in range(3):
                sf[b0 + j, k] = S[(R_SF + k) * LANES + j]


@njit(**_JIT)
def fm_kernel(x, w, wdot, p, out):
    """Batch propulsion force and moment (body): out (n, 6) = (0, 0, Fz, Mx, My, Mz)."""
    n = x.shape[0]
    pn = 1 if p.shape[0] > 1 else 0
    pt = np.ascontiguousarray(p.T).ravel()  # (NP * rows,): _prop_fm reads p[k * rows + column]
    rows = p.shape[0]
    for i in range(n):
        wi = w[i]
        di = wdot[i]
        fz, mx, my, mz = _prop_fm(x[i, 10], x[i, 11], wi[0], wi[1], wi[2], wi[3], di[0], di[1],
                                  di[2], di[3], pt, rows, i * pn)
        out[i, 0] = 0.0
        out[i, 1] = 0.0
        out[i, 2] = fz
        out[i, 3] = mx
        out[i, 4] = my
        out[i, 5] = mz
