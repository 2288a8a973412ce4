"""numba helper of the simulator loop: exit-status checks per vehicle (one call per tick)."""
from __future__ import annotations

import numpy as np
from numba import njit

from cfindi.dynamics import _kernels as _K
from cfindi.dynamics import sensors as _S


def _drop_stale_cache() -> None:
    """numba keys a function's disk cache on its own source file only: a cached ``tick_serial``
    would keep running an old plant/sensor kernel after those modules changed. Remove this
    module's cache entries when a dependency is newer than them (cheap, at import)."""
    import glob
    import os

    try:
        deps = max(os.path.getmtime(m.__file__) for m in (_K, _S))
        here = os.path.dirname(os.path.abspath(__file__))
        for path in glob.glob(os.path.join(here, "__pycache__", "_loop.*.nb[ic]")):
            if os.path.getmtime(path) < deps:
                os.remove(path)
    except OSError:  # read-only install or concurrent removal: numba recompiles if needed
        pass


_drop_stale_cache()

# limits vector layout
L_POS_ERR = 0      #: |pos - ref_pos| beyond this [m] -> DIVERGED
L_RATE = 1         #: |body rate| beyond this [rad/s] -> DIVERGED
L_CRASH_VZ = 2     #: floor contact with previous down speed above this [m/s] -> CRASHED
L_CRASH_TILT = 3   #: floor contact with tilt above this [rad] -> CRASHED
N_LIMITS = 4


@njit(cache=True, fastmath=False, nogil=True)
def check1(xi, prev_i, r, limits):
    """Exit status of one running vehicle after a step: 0 running, 1 DIVERGED, 2 CRASHED, 3 NaN.

    xi (17,) state, prev_i (2,) down speed [m/s] and tilt [rad] before the step (updated in place
    while running), r (>=3,) reference row (position 0:3), limits (N_LIMITS,).
    """
    for k in range(17):
        if not np.isfinite(xi[k]):
            return 3
    if not np.isfinite(r[0]):  # no position reference (attitude mode): only rate checks
        err = 0.0
    else:
        err = np.sqrt((xi[0] - r[0]) ** 2 + (xi[1] - r[1]) ** 2 + (xi[2] - r[2]) ** 2)
    rate = np.sqrt(xi[10] ** 2 + xi[11] ** 2 + xi[12] ** 2)
    c22 = 1.0 - 2.0 * (xi[6] ** 2 + xi[7] ** 2)
    tilt = np.arccos(min(1.0, max(-1.0, c22)))
    if xi[2] >= 0.0:
        if prev_i[0] > limits[L_CRASH_VZ] or max(tilt, prev_i[1]) > limits[L_CRASH_TILT]:
            return 2
    if err > limits[L_POS_ERR] or rate > limits[L_RATE]:
        return 1
    prev_i[0] = xi[5]
    prev_i[1] = tilt
    return 0


@njit(cache=True, fastmath=False, nogil=True)
def check_status(x, prev, ref, limits, t, status, status_time):
    """Update status (n,) int64 / status_time (n,) for states x (n, 17) after a step.

    ref (1|n, >=3) reference rows (position 0:3). Returns the number of vehicles still running.
    prev (n, 2) holds the down speed and tilt before the step (the floor contact levels a resting
    vehicle, so the touchdown is judged on the pre-contact values); updated in place.
    """
    n = x.shape[0]
    nr = 1 if ref.shape[0] > 1 else 0
    running = 0
    for i in range(n):
        if status[i] != 0:
            continue
        st = check1(x[i], prev[i], ref[i * nr], limits)
        if st != 0:
            status[i] = st
            status_time[i] = t
        else:
            running += 1
    return running


# Not cached on purpose: numba keys a cache on the function's own source file only, so a cached
# tick_serial kept running an old plant kernel after cfindi/dynamics/_kernels.py changed. Compiling
# this thin wrapper links the callees' (cached) code and costs ~0.3 s once per process.
@njit(cache=True, fastmath=False, nogil=True)
def tick_serial(x, u, d, p, dt, substeps, sf, noise, cfg, vbat, meas, prev, ref, limits, t,
                status, status_time):
    """One controller tick of a serial batch, fused: RK4 plant step in place (input held),
    status check, sensor sampling for the next tick. Returns the number of running vehicles."""
    _K._rk4_range(x, u, d, p, dt, substeps, x, sf, True, 0, x.shape[0])
    running = check_status(x, prev, ref, limits, t, status, status_time)
    _S.fill_measurement_kernel(x, sf, noise, cfg, vbat, meas)
    return running
