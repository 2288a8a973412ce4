"""Continuous-time quadrotor plant (thesis eqs 2.1-2.4, 2.17, 2.18, 2.29, 3.2) and RK4 stepping.

Public functions accept any leading batch shape: ``x`` (..., 17), ``u`` (..., 4), ``dist``
(..., 10) or None, ``params`` a :class:`~cfindi.params.VehicleParams`, a sequence of them (one per
vehicle of a 1-D batch) or a packed array from :func:`cfindi.dynamics.state.pack_params`.
Inputs broadcast against the state's batch shape. The work is done by the numba kernels in
:mod:`cfindi.dynamics._kernels` (one implementation for 1 or N vehicles).
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Union

import numpy as np

from cfindi.dynamics import _kernels as K
from cfindi.dynamics.state import NDIST, NP, NX, check_state, pack_params
from cfindi.errors import ConfigError
from cfindi.params.vehicle import VehicleParams

#: one vehicle, one per vehicle of a 1-D batch, or packed (state.pack_params)
ParamsLike = Union[VehicleParams, Sequence[VehicleParams], np.ndarray]

#: Batches at least this large use the parallel (prange) kernel by default. Measured on this
#: shared 2-core machine (docs/core-plant-sim.md): the serial block kernel does ~5e6 vehicle-steps/s
#: at N = 10 000 even with both cores loaded by other processes, the parallel one 1.3e6 - 6e6
#: (worker threads get descheduled), so parallel stepping is opt-in below this size
#: (``PlantStepper(..., parallel=True)``, ``step(..., parallel=True)``).
PARALLEL_THRESHOLD = 50_000

_ZERO_DIST = np.zeros((1, NDIST))


def _prep(x, u, dist, params, nu: int = 4):
    x = check_state(x)
    batch = x.shape[:-1]
    n = int(np.prod(batch)) if batch else 1
    x2 = np.ascontiguousarray(x.reshape(n, NX))
    u = np.asarray(u, dtype=np.float64)
    if u.shape[-1:] != (nu,):
        raise ConfigError(f"input must have shape (..., {nu}), got {u.shape}")
    u2 = np.ascontiguousarray(np.broadcast_to(u, (*batch, nu)).reshape(n, nu))
    if dist is None:
        d2 = _ZERO_DIST
    else:
        d = np.asarray(dist, dtype=np.float64)
        if d.shape[-1:] != (NDIST,):
            raise ConfigError(f"disturbance must have shape (..., {NDIST}), got {d.shape}")
        d2 = d.reshape(1, NDIST) if d.ndim == 1 else np.ascontiguousarray(
            np.broadcast_to(d, (*batch, NDIST)).reshape(n, NDIST))
    p = pack_params(params)
    p2 = p.reshape(1, NP) if p.ndim == 1 else np.ascontiguousarray(
        np.broadcast_to(p, (*batch, NP)).reshape(n, NP))
    return batch, n, x2, u2, d2, p2


def derivatives(x: np.ndarray, u: np.ndarray, *, params: ParamsLike, dist: np.ndarray | None = None
                ) -> np.ndarray:
    """State derivative dx/dt (..., 17) at state ``x`` with commanded rotor speeds ``u`` [rad/s]."""
    batch, n, x2, u2, d2, p2 = _prep(x, u, dist, params)
    dx = np.empty((n, NX))
    sf = np.empty((n, 3))
    K.deriv_kernel(x2, u2, d2, p2, dx, sf)
    return dx.reshape(*batch, NX)


def specific_force(x: np.ndarray, u: np.ndarray, *, params: ParamsLike, dist: np.ndarray | None = None
                   ) -> np.ndarray:
    """Specific force (non-gravitational acceleration) in body FRD [m/s^2], (..., 3).

    This is what an ideal accelerometer at the CG measures: about (0, 0, -g) in hover.
    """
    batch, n, x2, u2, d2, p2 = _prep(x, u, dist, params)
    dx = np.empty((n, NX))
    sf = np.empty((n, 3))
    K.deriv_kernel(x2, u2, d2, p2, dx, sf)
    return sf.reshape(*batch, 3)


def step(x: np.ndarray, u: np.ndarray, dt: float, *, params: ParamsLike, dist: np.ndarray | None = None,
         substeps: int = 1, out: np.ndarray | None = None, parallel: bool | None = None
         ) -> np.ndarray:
    """Advance ``x`` by ``dt`` [s] with ``substeps`` classical RK4 steps (input held constant).

    After each RK4 step the quaternion is renormalised and the floor constraint applied
    (z_NED <= 0; a vehicle that cannot lift off rests level with zero velocity and rates).
    """
    if not (dt > 0.0) or substeps < 1:
        raise ConfigError(f"step needs dt > 0 and substeps >= 1, got dt={dt}, substeps={substeps}")
    batch, n, x2, u2, d2, p2 = _prep(x, u, dist, params)
    sf = np.empty((n, 3))
    par = n >= PARALLEL_THRESHOLD if parallel is None else bool(parallel)
    if out is not None and (out.shape[-1:] != (NX,) or out.size != n * NX
                            or not out.flags.c_contiguous or out.dtype != np.float64):
        raise ConfigError(f"out must be a C-contiguous float64 array of shape {(*batch, NX)}")
    # the parallel kernel's arguments must not alias: step out-of-place and copy
    tmp = out is None or (par and np.shares_memory(out, x2))
    xo = np.empty((n, NX)) if tmp else out.reshape(n, NX)
    kern = K.step_kernel_par if par else K.step_kernel
    kern(x2, u2, d2, p2, float(dt), int(substeps), xo, sf, False)
    if out is None:
        return xo.reshape(*batch, NX)
    if tmp:
        out.reshape(n, NX)[...] = xo
    return out


def forces_moments(x: np.ndarray, rotor_speed: np.ndarray, *, params: ParamsLike,
                   rotor_accel: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame propulsion force [N] (..., 3) and moment [N m] (..., 3).

    Force (0, 0, -sum T_i). Moment: rotor thrust lever arms and drag torques (eq 2.17, firmware
    motor numbering), plus, if ``params.rotor_gyro``, the rotor gyroscopic moment -omega x h_r
    (body rates taken from ``x``) and the spin-up reaction torque -I_r sum(s_i dW_i/dt) about z
    (needs ``rotor_accel`` [rad/s^2]; zero if None). ``rotor_speed`` [rad/s] is used as given
    (the rotor speeds stored in ``x`` are ignored), so G1/G2 can be checked by finite differences.
    """
    x = check_state(x)
    batch = x.shape[:-1]
    n = int(np.prod(batch)) if batch else 1
    x2 = np.ascontiguousarray(x.reshape(n, NX))
    w = np.ascontiguousarray(np.broadcast_to(np.asarray(rotor_speed, float), (*batch, 4)).reshape(n, 4))
    wd = np.zeros((n, 4)) if rotor_accel is None else np.ascontiguousarray(
        np.broadcast_to(np.asarray(rotor_accel, float), (*batch, 4)).reshape(n, 4))
    p = pack_params(params)
    p2 = p.reshape(1, NP) if p.ndim == 1 else np.ascontiguousarray(
        np.broadcast_to(p, (*batch, NP)).reshape(n, NP))
    out = np.empty((n, 6))
    K.fm_kernel(x2, w, wd, p2, out)
    out = out.reshape(*batch, 6)
    return out[..., :3], out[..., 3:]


class PlantStepper:
    """Allocation-free stepper for a fixed batch (the simulator's inner loop).

    ``advance(x, u, d)`` integrates in place and (optionally) returns the body specific force at
    the new state; arrays must already be contiguous float64 of shape (n, 17), (n, 4), (1|n, 10).
    """

    def __init__(self, params: ParamsLike, n: int, dt: float, substeps: int = 1,
                 parallel: bool | None = None) -> None:
        if not (dt > 0.0) or substeps < 1:
            raise ConfigError(f"PlantStepper needs dt > 0, substeps >= 1 (got {dt}, {substeps})")
        p = pack_params(params)
        self.p = p.reshape(1, NP) if p.ndim == 1 else np.ascontiguousarray(p.reshape(-1, NP))
        if self.p.shape[0] not in (1, n):
            raise ConfigError(f"{self.p.shape[0]} parameter rows for a batch of {n}")
        self.n, self.dt, self.substeps = n, float(dt), int(substeps)
        self.sf = np.zeros((n, 3))
        self.parallel = n >= PARALLEL_THRESHOLD if parallel is None else bool(parallel)
        self._kern = K.step_kernel_par if self.parallel else K.step_kernel
        # the parallel kernel's arguments are noalias: give it a separate output buffer
        self._xo = np.empty((n, NX)) if self.parallel else None

    def advance(self, x: np.ndarray, u: np.ndarray, d: np.ndarray, want_sf: bool = True
                ) -> np.ndarray:
        """Advance ``x`` (n, 17) in place by dt; returns the specific force array (n, 3)."""
        if self._xo is None:
            self._kern(x, u, d, self.p, self.dt, self.substeps, x, self.sf, want_sf)
        else:
            self._kern(x, u, d, self.p, self.dt, self.substeps, self._xo, self.sf, want_sf)
            x[...] = self._xo
        return self.sf
