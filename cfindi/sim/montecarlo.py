"""Chunked Monte Carlo of the thesis INDI closed loop, in process or on a Dask cluster.

Vehicle ``i`` of a run (0 <= i < n) gets its mass, inertia and thrust/torque-coefficient factors
(uniform within +-``spread``) and its sensor noise from counter-based streams keyed by
(``seed``, i) only (cfindi.dynamics.sensors.counter_uniform / counter_normals). A vehicle's
trajectory therefore does not depend on which chunk or machine simulates it: in process and on
any Dask cluster, with any chunk size, the per-vehicle results are the same numbers
(tests/sim/test_montecarlo.py). The controller keeps the nominal model. Reference: hold
(0, 0, -1) m NED, x steps by ``step_m`` at ``step_time_s``.

A chunk returns per-vehicle summaries only (no trajectories), so N = 10^6 fits in memory.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cfindi.dynamics.disturbances import Disturbance
from cfindi.dynamics.sensors import SensorConfig, counter_uniform
from cfindi.dynamics.state import (
    NX, P_I, P_IINV, P_KF1, P_KF2, P_KM1, P_KM2, P_MASS, pack_params,
)
from cfindi.errors import ConfigError
from cfindi.params.vehicle import VehicleParams

HOVER_POS = (0.0, 0.0, -1.0)
#: per-vehicle result fields (arrays of length n) returned by a chunk
FIELDS = ("mass_factor", "inertia_factor", "thrust_factor", "status", "status_time",
          "final_position_error_m", "max_position_error_m", "rms_tracking_error_m")


@dataclass(frozen=True)
class MonteCarloSpec:
    """One Monte Carlo experiment (everything that determines its numbers)."""

    vehicle: VehicleParams
    n: int
    seed: int = 0
    spread: float = 0.2                 #: +- fraction of mass, inertia, thrust/torque coefficients
    duration: float = 8.0               #: [s] simulated per vehicle
    step_time_s: float = 1.0
    step_m: float = 1.0                 #: [m] x step of the position reference
    sensors: SensorConfig = field(default_factory=SensorConfig.crazyflie)
    plant_rate_hz: float = 1000.0
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)  #: [m/s] world NED
    log_every: int = 50                 #: controller ticks between the samples used for metrics
    #: (a chunk holds its logs: ~n_chunk x duration x 500/log_every x 400 B, 200 MB for 5000 x 10 s)

    def __post_init__(self) -> None:
        if not (isinstance(self.n, (int, np.integer)) and self.n >= 1):
            raise ConfigError(f"Monte Carlo needs n >= 1 vehicles, got {self.n!r}")
        if not (isinstance(self.seed, (int, np.integer)) and self.seed >= 0):
            raise ConfigError(f"Monte Carlo seed must be an integer >= 0, got {self.seed!r}")
        if not (0.0 <= self.spread < 1.0):
            raise ConfigError(f"spread must be in [0, 1), got {self.spread}")
        if not (self.duration > 0 and np.isfinite(self.duration)):
            raise ConfigError(f"duration must be > 0 s, got {self.duration}")
        if self.log_every < 1:
            raise ConfigError("log_every must be >= 1")


def factors(spec: MonteCarloSpec, ids: np.ndarray) -> np.ndarray:
    """(len(ids), 3) mass, inertia, thrust factors of vehicles ``ids`` (pure in (seed, id))."""
    ids = np.asarray(ids, dtype=np.int64)
    u = np.array([[counter_uniform(spec.seed, int(i), 0, c) for c in range(3)] for i in ids]
                 ).reshape(len(ids), 3)
    return 1.0 - spec.spread + 2.0 * spec.spread * u


def _packed(spec: MonteCarloSpec, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-vehicle packed plant parameters (n, NP) and hover initial states (n, 17)."""
    v = spec.vehicle
    p = np.array(np.broadcast_to(pack_params(v), (len(f), pack_params(v).shape[0])))
    p[:, P_MASS] *= f[:, 0]
    inertia = v.inertia_matrix[None] * f[:, 1, None, None]
    p[:, P_I:P_I + 9] = inertia.reshape(-1, 9)
    p[:, P_IINV:P_IINV + 9] = np.linalg.inv(inertia).reshape(-1, 9)
    for k in (P_KF1, P_KF2, P_KM1, P_KM2):
        p[:, k] *= f[:, 2]
    x0 = np.zeros((len(f), NX))
    x0[:, 0:3] = HOVER_POS
    x0[:, 9] = 1.0
    t = p[:, P_MASS] * v.gravity / 4.0
    a, b = p[:, P_KF2], p[:, P_KF1]
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.where(a == 0.0, t / b, (-b + np.sqrt(b * b + 4.0 * a * t)) / (2.0 * a))
    x0[:, 13:17] = w[:, None]
    return p, x0


#: vehicles per simulate() call inside a chunk: bounds a chunk's memory (its metric logs take
#: ~duration x 500/log_every x 400 B per vehicle, 40 MB for 1000 x 10 s) whatever the chunk size;
#: per-vehicle results do not depend on it (counter noise streams, lanes independent)
MAX_BATCH = 1000


def run_chunk(spec: MonteCarloSpec, i0: int, i1: int) -> dict[str, np.ndarray]:
    """Simulate vehicles i0..i1-1 of ``spec``; per-vehicle summaries (FIELDS) plus ``wall_s``.

    The chunk runs in pieces of at most :data:`MAX_BATCH` vehicles (bounded memory)."""
    if not (0 <= i0 < i1 <= spec.n):
        raise ConfigError(f"chunk [{i0}, {i1}) outside 0..{spec.n}")
    t0 = time.perf_counter()
    step = max(1, int(MAX_BATCH))
    pieces = [_run_piece(spec, a, min(i1, a + step)) for a in range(i0, i1, step)]
    out = {k: np.concatenate([pc[k] for pc in pieces]) for k in pieces[0]}
    out["wall_s"] = np.array([time.perf_counter() - t0])
    return out


def _run_piece(spec: MonteCarloSpec, i0: int, i1: int) -> dict[str, np.ndarray]:
    from cfindi.sim.scenarios import make_controller, step_reference
    from cfindi.sim.simulate import simulate

    ids = np.arange(i0, i1, dtype=np.int64)
    f = factors(spec, ids)
    p, x0 = _packed(spec, f)
    res = simulate(make_controller("thesis", spec.vehicle), spec.vehicle, duration=spec.duration,
                   reference=step_reference(((spec.step_time_s, spec.step_m),), HOVER_POS),
                   x0=x0, disturbance=Disturbance(wind=tuple(spec.wind)), sensors=spec.sensors,
                   seed=int(spec.seed), plant_rate_hz=spec.plant_rate_hz, batch=len(ids),
                   log_every=spec.log_every, record_ctrl=False, engine="fused", noise_ids=ids,
                   stop_on_failure=False, packed_params=p)
    err = np.linalg.norm(res.x[..., 0:3] - res.ref[:, None, 0:3], axis=-1)  # (samples, n)
    return {"ids": ids, "mass_factor": f[:, 0], "inertia_factor": f[:, 1],
            "thrust_factor": f[:, 2], "status": res.status.astype(np.int64),
            "status_time": res.status_time,
            "final_position_error_m": np.linalg.norm(res.x_final[:, 0:3] - res.ref[-1, 0:3], axis=-1),
            "max_position_error_m": err.max(axis=0),
            "rms_tracking_error_m": np.sqrt(np.mean(err ** 2, axis=0))}


def chunks(n: int, chunk: int) -> list[tuple[int, int]]:
    """[(i0, i1), ...] covering 0..n-1 in pieces of at most ``chunk`` vehicles."""
    if chunk < 1:
        raise ConfigError(f"chunk size must be >= 1, got {chunk}")
    return [(i, min(n, i + chunk)) for i in range(0, n, chunk)]


def _merge(parts: list[dict[str, np.ndarray]], n: int) -> dict[str, np.ndarray]:
    out = {k: np.empty(n, dtype=np.int64 if k == "status" else np.float64) for k in FIELDS}
    for part in parts:
        for k in FIELDS:
            out[k][part["ids"]] = part[k]
    return out


def run(spec: MonteCarloSpec, *, chunk: int = 2000, dask: str | None | bool = False,
        progress: Callable[[int, int], None] | None = None, retries: int = 2,
        workers: int = 2, client=None) -> tuple[dict[str, np.ndarray], dict]:
    """Run ``spec`` in chunks: in process (``dask=False``), on the Dask scheduler at address
    ``dask`` (str), or on a new local cluster of ``workers`` single-thread processes
    (``dask=None`` or ``True``). ``progress(done, total)`` after each chunk. A chunk whose worker
    is lost is re-run (up to ``retries`` times) elsewhere; ``client``: an existing
    ``distributed.Client`` to use instead. Returns (per-vehicle arrays, info)."""
    parts_idx = chunks(spec.n, chunk)
    t0 = time.perf_counter()
    info: dict = {"n": spec.n, "chunks": len(parts_idx), "chunk": chunk, "seed": spec.seed}
    if dask is False:
        parts = []
        for i0, i1 in parts_idx:
            parts.append(run_chunk(spec, i0, i1))
            if progress:
                progress(len(parts), len(parts_idx))
        info["executor"] = "in-process"
    else:
        from cfindi.sim import montecarlo_dask

        parts = montecarlo_dask.run_chunks(run_chunk, spec, parts_idx,
                                           None if dask is True else dask,
                                           progress=progress, retries=retries, workers=workers,
                                           info=info, client=client)
    info["wall_s"] = time.perf_counter() - t0
    info["chunk_compute_s"] = float(sum(p["wall_s"][0] for p in parts))
    out = _merge(parts, spec.n)
    info["vehicle_steps"] = float(spec.n * round(spec.duration * spec.plant_rate_hz))
    info["vehicle_steps_per_s"] = info["vehicle_steps"] / info["wall_s"]
    return out, info


def summary(res: dict[str, np.ndarray], info: dict) -> dict:
    """JSON-ready spread of every metric over the vehicles and the exit-status counts."""
    from cfindi.sim.result import ExitStatus

    def spread(a):
        a = np.asarray(a, float)
        a = a[np.isfinite(a)]
        if not len(a):
            return None
        return {"mean": float(a.mean()), "std": float(a.std()), "min": float(a.min()),
                "p5": float(np.percentile(a, 5)), "p50": float(np.median(a)),
                "p95": float(np.percentile(a, 95)), "max": float(a.max())}

    counts = {e.name: int(np.sum(res["status"] == e)) for e in ExitStatus}
    return {"status_counts": counts, **{k: spread(res[k]) for k in FIELDS if k != "status"},
            "run": info}


def warm_up() -> None:
    """Compile/load the fused kernels (serial and prange) and the counter-noise kernels."""
    from cfindi.params import load_vehicle

    spec = MonteCarloSpec(load_vehicle("thesis"), n=2 * _fused_lanes(), duration=0.02)
    run_chunk(spec, 0, spec.n)  # serial fused loop + counter streams
    from cfindi.sim import _fused

    thr = _fused.PARALLEL_THRESHOLD
    _fused.PARALLEL_THRESHOLD = 1
    try:
        run_chunk(spec, 0, spec.n)  # prange kernel
    finally:
        _fused.PARALLEL_THRESHOLD = thr


def _fused_lanes() -> int:
    from cfindi.sim._fused import LANES

    return LANES
