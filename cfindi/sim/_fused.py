"""Fused simulator loop for the thesis INDI controller: one compiled kernel runs many ticks.

Per controller tick k (same order and arithmetic as the per-tick loop in simulate.py, so the
results are bitwise identical): thesis INDI step (cfindi.control.thesis._step1) -> log row ->
RK4 plant step(s) held at that command (cfindi.dynamics._kernels._rk4_block) -> exit-status
check (_loop.check1) -> sensor sample for the next tick (sensors.measure1).

Speed comes from (measured, docs/core-plant-sim.md): no Python or kernel boundary per tick;
time blocking — a block of ``LANES`` vehicles stays in the plant's structure-of-arrays scratch
(and in L1 cache) for a whole chunk of ticks instead of every vehicle being streamed through
memory once per tick; optional prange over vehicle blocks.
"""
from __future__ import annotations

import os

# numba's OpenMP layer (libgomp) reads this when the first prange kernel starts its threads.
# Passive waiting: a thread that reaches a barrier sleeps instead of spinning, so on a shared
# machine it does not burn the CPU the other thread needs (measured on this 2-core VM at load
# 7-8, N = 10 000 closed loop: 2.2 -> 2.6e6 vehicle-steps/s wall, interleaved runs;
# docs/core-plant-sim.md). The kernels' parallel regions last ~0.1-1 s, so the wake-up latency
# does not matter. An explicit OMP_WAIT_POLICY in the environment wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

from cfindi.control import thesis as _T  # noqa: E402
from cfindi.dynamics import _kernels as _K  # noqa: E402
from cfindi.dynamics import sensors as _S  # noqa: E402
from cfindi.dynamics.state import NDIST, NP, NX  # noqa: E402
from cfindi.sim import _loop  # noqa: E402

LANES = _K.LANES
#: batches of at least this many vehicles use the prange kernel (both cores); measured on this
#: shared 2-core VM, docs/core-plant-sim.md
PARALLEL_THRESHOLD = 512
#: ticks per kernel call for batches (vehicles x ticks per chunk ~ this many vehicle-ticks)
CHUNK_VEHICLE_TICKS = 4_000_000


def _drop_stale_cache() -> None:
    """numba keys a disk cache on the function's own file: drop ours when a callee changed."""
    import glob
    import os

    from cfindi.control import filters, indi_inner, indi_outer, mathutil

    try:
        deps = max(os.path.getmtime(m.__file__) for m in
                   (_K, _S, _T, _loop, filters, indi_inner, indi_outer, mathutil))
        here = os.path.dirname(os.path.abspath(__file__))
        for path in glob.glob(os.path.join(here, "__pycache__", "_fused.*.nb[ic]")):
            if os.path.getmtime(path) < deps:
                os.remove(path)
    except OSError:  # read-only install or concurrent removal: numba recompiles if needed
        pass


_drop_stale_cache()


def _scratch(groups: int) -> tuple[np.ndarray, ...]:
    """Per-group work arrays of :func:`_run_blocks` (S, wk, g4, g3, xi, sfi, zc), leading axis
    ``groups``: allocated here so the kernel needs no allocation and can run without numba's
    reference counting (below)."""
    return (np.zeros((groups, _K.N_ROWS * LANES)), np.zeros((groups, _T.N_WK)),
            np.zeros((groups, 2, 4, 4)), np.zeros((groups, 2, 3, 3)), np.zeros((groups, NX)),
            np.zeros((groups, 3)), np.zeros((groups, _S.N_NOISE)))


# _nrt=False: no allocation inside, so numba's runtime is not needed; without it every array
# view (CS[i], MEAS[i], the controller's slices of its state and scratch) is created without an
# atomic incref/decref pair. perf showed NRT_incref/NRT_decref (lock incq/decq) taking ~58 % of
# the controller's samples: thesis step 454 -> 236 ns, same bits (docs/core-plant-sim.md).
@njit(cache=True, fastmath=False, nogil=True, error_model="numpy", _nrt=False)
def _run_blocks(b0, b1, k0, k1, X, CS, MEAS, U, SF, PREV, STATUS, STIME, FTICK, p, d_all,
                ref_rows, noise, m_row0, noisy, nseed, nids, cfg, vbat, pi, po, dec, dt, substeps,
                lim, log_every, Lx, Lu, Lm, Lsf, Lc, S, wk, g4, g3, xi, sfi, zc, stop_block):
    """Advance vehicle blocks b0..b1-1 (LANES vehicles each) over ticks k0..k1-1 in place.

    ``noisy``: 0 none (noise row 0), 1 rows of ``noise`` (measurement m at row m - m_row0),
    2 per-vehicle counter streams (sensors.counter_normals with ``nseed``, ``nids[i]``).
    FTICK[i] <- k + 1 of the tick after which vehicle i stopped running. With ``stop_block``
    the loop ends after the tick at which no vehicle of the (single) block runs. Returns the
    number of ticks done (k1, or earlier with stop_block).
    """
    n = X.shape[0]
    for q in range(S.shape[0]):  # S and zc start at zero, as freshly allocated ones did
        S[q] = 0.0
    for q in range(zc.shape[0]):
        zc[q] = 0.0
    nz = zc.shape[0] if cfg[12] != 0.0 else _S.Z_ROTOR  # no rotor sensor: its draws unused
    h = dt / substeps
    nr = 1 if ref_rows.shape[1] > 1 else 0
    nn = 1 if noise.shape[1] > 1 else 0
    nd = d_all.shape[0]
    shared_p = p.shape[0] == 1
    log_c = Lc.shape[0] > 0
    nm = MEAS.shape[1]
    ncs = CS.shape[1]
    done = k1
    for b in range(b0, b1):
        i0 = b * LANES
        nb = min(LANES, n - i0)
        for j in range(LANES):
            for k in range(NDIST):
                S[(_K.R_D + k) * LANES + j] = d_all[0, 0, k]
            for k in range(NP):
                S[(_K.R_P + k) * LANES + j] = p[0 if shared_p else i0 + min(j, nb - 1), k]
        for j in range(nb):
            for k in range(NX):
                S[(_K.R_X + k) * LANES + j] = X[i0 + j, k]
            for k in range(3):
                S[(_K.R_SF + k) * LANES + j] = SF[i0 + j, k]
        for k in range(k0, k1):
            for j in range(nb):
                i = i0 + j
                _T._step1(CS[i], pi, po, MEAS[i], ref_rows[k, i * nr], dec, U[i], wk, g4, g3)
                for c in range(4):
                    S[(_K.R_U + c) * LANES + j] = U[i, c]
            if log_every > 0 and k % log_every == 0:
                jl = k // log_every
                for j in range(nb):
                    i = i0 + j
                    for c in range(NX):
                        Lx[jl, i, c] = S[(_K.R_X + c) * LANES + j]
                    for c in range(3):
                        Lsf[jl, i, c] = S[(_K.R_SF + c) * LANES + j]
                    for c in range(4):
                        Lu[jl, i, c] = U[i, c]
                    for c in range(nm):  # element loops: no slice views per tick (measured)
                        Lm[jl, i, c] = MEAS[i, c]
                    if log_c:
                        for c in range(ncs):
                            Lc[jl, i, c] = CS[i, c]
            if nd > 1:
                for j in range(nb):
                    for c in range(NDIST):
                        S[(_K.R_D + c) * LANES + j] = d_all[k, 0, c]
            _K._rk4_block(S, nb, h, substeps, True)
            t = (k + 1) * dt
            zrow = k + 1 - m_row0 if noisy == 1 else 0
            running = 0
            for j in range(nb):
                i = i0 + j
                for c in range(NX):
                    xi[c] = S[(_K.R_X + c) * LANES + j]
                for c in range(3):
                    sfi[c] = S[(_K.R_SF + c) * LANES + j]
                if STATUS[i] == 0:
                    st = _loop.check1(xi, PREV[i], ref_rows[k, i * nr], lim)
                    if st != 0:
                        STATUS[i] = st
                        STIME[i] = t
                        FTICK[i] = k + 1
                    else:
                        running += 1
                if noisy == 2:
                    _S.counter_normals_n(nseed, nids[i], k + 1, zc, nz)
                    _S.measure1(xi, sfi, zc, cfg, vbat, MEAS[i])
                else:
                    _S.measure1(xi, sfi, noise[zrow, i * nn], cfg, vbat, MEAS[i])
            if stop_block and running == 0:
                done = k + 1
                break
        for j in range(nb):
            for c in range(NX):
                X[i0 + j, c] = S[(_K.R_X + c) * LANES + j]
            for c in range(3):
                SF[i0 + j, c] = S[(_K.R_SF + c) * LANES + j]
    return done


@njit(cache=True, fastmath=False, nogil=True, parallel=True, error_model="numpy")
def _run_blocks_par(ngroups, k0, k1, X, CS, MEAS, U, SF, PREV, STATUS, STIME, FTICK, p, d_all,
                    ref_rows, noise, m_row0, noisy, nseed, nids, cfg, vbat, pi, po, dec, dt,
                    substeps, lim, log_every, Lx, Lu, Lm, Lsf, Lc, S, wk, g4, g3, xi, sfi, zc):
    """:func:`_run_blocks` over all blocks, split into ``ngroups`` contiguous groups (prange),
    group g with scratch row g of :func:`_scratch`."""
    nblk = (X.shape[0] + LANES - 1) // LANES
    for g in prange(ngroups):
        _run_blocks(g * nblk // ngroups, (g + 1) * nblk // ngroups, k0, k1, X, CS, MEAS, U, SF,
                    PREV, STATUS, STIME, FTICK, p, d_all, ref_rows, noise, m_row0, noisy, nseed,
                    nids, cfg, vbat, pi, po, dec, dt, substeps, lim, log_every, Lx, Lu, Lm, Lsf,
                    Lc, S[g], wk[g], g4[g], g3[g], xi[g], sfi[g], zc[g], False)


def run(controller, *, n_ticks: int, dt: float, substeps: int, x, cs, meas, u, sf, prev, status,
        status_time, packed, d_all, ref_rows, noise, draw_noise, block: int, cfg, vbat: float,
        lim, log_every: int, logs, stop_on_failure: bool, parallel: bool | None = None,
        noise_ids: np.ndarray | None = None, seed: int = 0) -> int:
    """Run ticks 0..n_ticks-1 of a ThesisINDI closed loop in place; returns the ticks done.

    Arrays as in simulate.py (flattened (n, k)); ``noise`` is the first block of draws and
    ``draw_noise()`` returns the next block (None: noiseless), consumed exactly as the per-tick
    loop does, so the random stream and the results are the same. ``logs`` = (Lx, Lu, Lm, Lsf,
    Lc) with Lc of length 0 when the controller state is not recorded. ``noise_ids`` (n,)
    int64: per-vehicle counter streams keyed by (``seed``, id) instead (``noise`` is then only
    a (1, 1, N_NOISE) placeholder).
    """
    n = x.shape[0]
    nblk = (n + LANES - 1) // LANES
    par = n >= PARALLEL_THRESHOLD if parallel is None else bool(parallel)
    noisy = 2 if noise_ids is not None else (1 if draw_noise is not None else 0)
    nids = np.zeros(1, dtype=np.int64) if noise_ids is None else noise_ids
    nseed = int(seed)
    Lx, Lu, Lm, Lsf, Lc = logs
    ftick = np.zeros(n, dtype=np.int64)
    args_tail = (packed, d_all, ref_rows)
    ctl = (controller.p_inner, controller.p_outer, int(controller.decimation))
    single = nblk == 1
    ngroups = min(nblk, 64) if par and not single else 1
    scr = _scratch(ngroups)
    scr0 = tuple(a[0] for a in scr)
    chunk = n_ticks if single else max(16, CHUNK_VEHICLE_TICKS // n)
    k, m_row0 = 0, 0
    while k < n_ticks:
        k1 = min(n_ticks, k + chunk)
        if noisy == 1:
            if k + 1 >= m_row0 + block:  # measurement k+1 is in the next block of draws
                noise = draw_noise()
                m_row0 += block
            k1 = min(k1, m_row0 + block - 1)
        common = (noise, m_row0, noisy, nseed, nids, cfg, vbat, *ctl, dt, substeps, lim, log_every,
                  Lx, Lu, Lm, Lsf, Lc)
        if single:
            done = _run_blocks(0, 1, k, k1, x, cs, meas, u, sf, prev, status, status_time, ftick,
                               *args_tail, *common, *scr0, stop_on_failure)
            if done < k1 or (stop_on_failure and not np.any(status == 0)):
                return done
            k = k1
            continue
        snap = [a.copy() for a in (x, cs, meas, sf, prev, status, status_time, ftick)] \
            if stop_on_failure else None
        _chunk(par, nblk, k, k1, x, cs, meas, u, sf, prev, status, status_time, ftick,
               args_tail, common, scr)
        if stop_on_failure and not np.any(status == 0):
            k_end = int(ftick.max())  # the tick after which the last vehicle stopped
            for a, s in zip((x, cs, meas, sf, prev, status, status_time, ftick), snap):
                a[...] = s
            if k_end > k:
                _chunk(par, nblk, k, k_end, x, cs, meas, u, sf, prev, status, status_time,
                       ftick, args_tail, common, scr)
            return k_end
        k = k1
    return n_ticks


def _chunk(par, nblk, k0, k1, x, cs, meas, u, sf, prev, status, status_time, ftick, args_tail,
           common, scr) -> None:
    if par:
        _run_blocks_par(scr[0].shape[0], k0, k1, x, cs, meas, u, sf, prev, status, status_time,
                        ftick, *args_tail, *common, *scr)
    else:
        _run_blocks(0, nblk, k0, k1, x, cs, meas, u, sf, prev, status, status_time, ftick,
                    *args_tail, *common, *(a[0] for a in scr), False)
