"""State, input, disturbance and packed-parameter layouts of the plant (binding interface).

State ``x`` has shape ``(..., 17)``, float64:

==========  =====  ==========================================================
slice       unit   content
==========  =====  ==========================================================
``POS``     m      position, world NED
``VEL``     m/s    velocity, world NED
``QUAT``    --     attitude quaternion [qx, qy, qz, qw], body FRD -> world NED
``RATES``   rad/s  body rates p, q, r (FRD)
``ROTORS``  rad/s  rotor speeds M1..M4 (firmware numbering)
==========  =====  ==========================================================

Input ``u`` (..., 4): commanded rotor speeds [rad/s] (first-order lag, clipped to
[omega_min, omega_max]).

Disturbance ``dist`` (..., 10): external force (world NED) [N] 0:3, external torque (body FRD)
[N m] 3:6, extra mass at the CG [kg] 6, wind velocity (world NED) [m/s] 7:10. See
:mod:`cfindi.dynamics.disturbances` for time schedules.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cfindi.errors import ConfigError
from cfindi.params.vehicle import ROTOR_SPIN_Z, ROTOR_X_SIGN, ROTOR_Y_SIGN, VehicleParams

NX = 17
POS = slice(0, 3)
VEL = slice(3, 6)
QUAT = slice(6, 10)
RATES = slice(10, 13)
ROTORS = slice(13, 17)
# scalar indices
IX, IY, IZ = 0, 1, 2
IVX, IVY, IVZ = 3, 4, 5
IQX, IQY, IQZ, IQW = 6, 7, 8, 9
IP, IQ, IR = 10, 11, 12
IW1 = 13

NU = 4

NDIST = 10
D_FORCE = slice(0, 3)
D_TORQUE = slice(3, 6)
D_MASS = 6
D_WIND = slice(7, 10)

# ---- packed parameter vector (input of the numba kernels) ----------------------------------
P_MASS = 0
P_G = 1
P_I = 2            # 9 entries, row-major inertia
P_IINV = 11        # 9 entries, row-major inverse inertia
P_RX = 20          # 4 rotor x positions [m]
P_RY = 24          # 4 rotor y positions [m]
P_SPIN = 28        # 4 spin signs along body +z
P_KF1 = 32
P_KF2 = 33
P_KM1 = 34
P_KM2 = 35
P_IR = 36
P_TAU = 37
P_WMIN = 38
P_WMAX = 39
P_DLIN = 40        # 3
P_DROT = 43        # 3
P_GYRO = 46        # 1.0 / 0.0
NP = 47


def pack_params(params: VehicleParams | Sequence[VehicleParams] | np.ndarray) -> np.ndarray:
    """Packed kernel parameters: (NP,) for one vehicle, (N, NP) for a sequence (one per vehicle).

    An ndarray whose last axis is NP is passed through (already packed).
    """
    if isinstance(params, np.ndarray):
        if params.shape[-1] != NP:
            raise ConfigError(f"packed parameters must have last axis {NP}, got {params.shape}")
        return np.ascontiguousarray(params, dtype=np.float64)
    if isinstance(params, VehicleParams):
        return _pack_one(params)
    return np.stack([_pack_one(p) for p in params])


_PACK_CACHE: dict[VehicleParams, np.ndarray] = {}


def _pack_one(p: VehicleParams) -> np.ndarray:
    try:
        cached = _PACK_CACHE.get(p)
    except TypeError:  # unhashable (should not happen with frozen tuples)
        cached = None
    if cached is not None:
        return cached
    v = np.zeros(NP)
    v[P_MASS] = p.mass
    v[P_G] = p.gravity
    inertia = p.inertia_matrix
    v[P_I:P_I + 9] = inertia.ravel()
    v[P_IINV:P_IINV + 9] = np.linalg.inv(inertia).ravel()
    v[P_RX:P_RX + 4] = np.array(ROTOR_X_SIGN) * p.lever_x
    v[P_RY:P_RY + 4] = np.array(ROTOR_Y_SIGN) * p.lever_y
    v[P_SPIN:P_SPIN + 4] = ROTOR_SPIN_Z
    v[P_KF1], v[P_KF2], v[P_KM1], v[P_KM2] = p.thrust_lin, p.thrust_quad, p.torque_lin, p.torque_quad
    v[P_IR], v[P_TAU] = p.rotor_inertia, p.motor_tau
    v[P_WMIN], v[P_WMAX] = p.omega_min, p.omega_max
    v[P_DLIN:P_DLIN + 3] = p.drag_lin
    v[P_DROT:P_DROT + 3] = p.drag_rotor
    v[P_GYRO] = 1.0 if p.rotor_gyro else 0.0
    v.setflags(write=False)
    try:
        _PACK_CACHE[p] = v
    except TypeError:
        pass
    return v


def hover_state(params: VehicleParams, position: Sequence[float] = (0.0, 0.0, -1.0),
                yaw: float = 0.0, batch: int | tuple[int, ...] | None = None) -> np.ndarray:
    """State at rest at ``position`` (NED, m) with heading ``yaw`` [rad], rotors at hover speed."""
    x = np.zeros(NX)
    x[POS] = position
    x[IQZ] = np.sin(yaw / 2.0)
    x[IQW] = np.cos(yaw / 2.0)
    x[ROTORS] = params.hover_rotor_speed()
    if batch is not None:
        shape = (batch,) if isinstance(batch, int) else tuple(batch)
        x = np.broadcast_to(x, (*shape, NX)).copy()
    return x


def check_state(x: np.ndarray) -> np.ndarray:
    """Return ``x`` as a float64 array of shape (..., 17), or raise ConfigError."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 0 or x.shape[-1] != NX:
        raise ConfigError(f"state must have shape (..., {NX}), got {x.shape}")
    return x
