"""Closed-loop simulation: discrete controller (cfindi.control.base protocol) + continuous plant.

Timing per controller tick k (t_k = k/rate): sample the sensors at x(t_k), run the controller,
hold its command (ZOH) while the plant integrates [t_k, t_k+1) with RK4 at ``plant_rate_hz``.
One implementation for one vehicle or a batch (parameters may differ per vehicle).
"""
from __future__ import annotations

import functools
import inspect
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from cfindi.control.base import (
    MODE_POSITION, N_REF, OUTPUT_PWM, OUTPUT_ROTOR_SPEED, R_MODE, Controller,
)
from cfindi.dynamics import actuators
from cfindi.dynamics.disturbances import Disturbance
from cfindi.dynamics.plant import PlantStepper, specific_force
from cfindi.dynamics.sensors import (
    N_MEAS, N_NOISE, SensorConfig, counter_normals_batch, fill_measurement_kernel,
)
from cfindi.dynamics.state import NDIST, NP, NX, P_KF1, P_KF2, hover_state, pack_params
from cfindi.errors import ConfigError
from cfindi.params.vehicle import VehicleParams
from cfindi.sim import _fused, _loop
from cfindi.sim.result import ExitStatus, SimResult


_IDEAL = SensorConfig.ideal()  # frozen: shared default (constructing one costs ~50 us)


@dataclass(frozen=True)
class SimLimits:
    """Failure criteria (checked after every controller tick)."""

    max_pos_error: float = 10.0     #: [m] distance to the position reference -> DIVERGED
    max_rate: float = 60.0          #: [rad/s] body-rate norm -> DIVERGED
    crash_speed: float = 1.0        #: [m/s] down speed at floor contact -> CRASHED
    crash_tilt: float = np.radians(60.0)  #: [rad] tilt at floor contact -> CRASHED

    def vector(self) -> np.ndarray:
        return np.array([self.max_pos_error, self.max_rate, self.crash_speed, self.crash_tilt])


def hold_reference(position: Sequence[float], yaw: float = 0.0) -> Callable[[np.ndarray], np.ndarray]:
    """Reference function: hold ``position`` (NED) and ``yaw`` in position mode."""
    row = np.zeros(N_REF)
    row[0:3] = position
    row[9] = yaw
    row[R_MODE] = MODE_POSITION

    def ref(t: np.ndarray) -> np.ndarray:
        return np.broadcast_to(row, (len(t), N_REF)).copy()

    return ref


@functools.lru_cache(maxsize=64)
def _init_takes_meas(cls: type) -> bool:
    """Whether ``cls.init`` accepts ``meas=`` (inspect.signature costs ~0.1 ms: once per class)."""
    try:
        return "meas" in inspect.signature(cls.init).parameters
    except (TypeError, ValueError):
        return False


def _init_controller(controller, batch: tuple[int, ...], meas0: np.ndarray) -> np.ndarray:
    if _init_takes_meas(type(controller)):
        return np.ascontiguousarray(controller.init(batch, meas=meas0), dtype=np.float64)
    return np.ascontiguousarray(controller.init(batch), dtype=np.float64)


def simulate(controller: Controller, params: VehicleParams | Sequence[VehicleParams], *,
             duration: float,
             reference: Callable[[np.ndarray], np.ndarray] | np.ndarray | None = None,
             x0: np.ndarray | None = None, disturbance: Disturbance | None = None, sensors: SensorConfig | None = None,
             seed: int | None = 0, plant_rate_hz: float = 1000.0, rk4_substeps: int = 1,
             batch: int | tuple[int, ...] | None = None, vbat: float | None = None,
             log_every: int = 1, record_ctrl: bool = True, limits: SimLimits = SimLimits(),
             stop_on_failure: bool = True, engine: str = "auto",
             noise_ids: np.ndarray | None = None,
             packed_params: np.ndarray | None = None) -> SimResult:
    """Run ``controller`` on the plant with ``params`` for ``duration`` seconds.

    * ``params``: plant parameters, or one per vehicle (the controller keeps its own model).
    * ``reference``: function of the tick times (n,) -> (n, N_REF) or (n, *batch, N_REF), or such
      an array; default: hold the initial position.
    * ``x0``: (17,) or (*batch, 17); default hover at (0, 0, -1) m NED.
    * ``plant_rate_hz``: integer multiple of ``controller.rate_hz``; RK4 with ``rk4_substeps`` per
      plant step. ``log_every``: record every k-th controller tick (0: only the final state).
    * ``vbat``: battery voltage [V] seen by PWM controllers and the measurement (default: the
      vehicle's nominal voltage, NaN for vehicles without a motor map).
    * ``engine``: ``"fused"`` (one compiled loop, thesis INDI only), ``"loop"`` (one kernel call
      per component and tick, any controller) or ``"auto"`` (fused when possible). Both give
      bitwise-identical results (tests/sim/test_fused.py).
    * ``noise_ids``: (n,) distinct ints >= 0, one per vehicle: sensor noise from per-vehicle
      counter streams keyed by (``seed``, id), so a vehicle's noise does not depend on the batch
      it runs in (Monte Carlo chunks; fused engine only). Default: one numpy Generator stream.
    * ``packed_params``: (n, NP) per-vehicle plant parameters (cfindi.dynamics.state layout)
      used instead of packing ``params`` (which then only names the vehicle and gives gravity
      and the motor map): large Monte Carlo batches without n VehicleParams objects.
    """
    t_setup0 = _time.perf_counter()
    if engine not in ("auto", "fused", "loop"):
        raise ConfigError(f"engine must be 'auto', 'fused' or 'loop', got {engine!r}")
    fusable = type(controller).__name__ == "ThesisINDI" and controller.output == OUTPUT_ROTOR_SPEED
    if engine == "fused" and not fusable:
        raise ConfigError(f"the fused engine runs the thesis INDI only, not {controller.name!r}")
    if not (duration > 0 and np.isfinite(duration)):
        raise ConfigError(f"duration must be a positive number of seconds, got {duration}")
    plist = [params] if isinstance(params, VehicleParams) else list(params)
    if not plist:
        raise ConfigError("no vehicle parameters given")
    p0 = plist[0]
    rate = float(controller.rate_hz)
    ratio = plant_rate_hz / rate
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
        raise ConfigError(f"plant_rate_hz ({plant_rate_hz}) must be an integer multiple of the "
                          f"controller rate ({rate} Hz)")
    if controller.output not in (OUTPUT_ROTOR_SPEED, OUTPUT_PWM):
        raise ConfigError(f"unknown controller output {controller.output!r}")
    if controller.output == OUTPUT_PWM and p0.motor_map is None:
        raise ConfigError(f"controller {controller.name!r} outputs PWM but vehicle {p0.name!r} has "
                          f"no motor_map")
    # ----- batch and initial state ------------------------------------------------------------
    if batch is None:
        if x0 is not None and np.ndim(x0) > 1:
            bshape = tuple(np.shape(x0)[:-1])
        elif len(plist) > 1:
            bshape = (len(plist),)
        else:
            bshape = ()
    else:
        bshape = (batch,) if isinstance(batch, int) else tuple(batch)
    n = int(np.prod(bshape)) if bshape else 1
    if len(plist) not in (1, n):
        raise ConfigError(f"{len(plist)} parameter sets for a batch of {n}")
    if packed_params is not None:
        packed = np.ascontiguousarray(packed_params, dtype=np.float64).reshape(-1, NP)
        if packed.shape[0] not in (1, n) or len(plist) != 1:
            raise ConfigError(f"packed_params needs 1 or {n} rows of {NP} and one VehicleParams")
    else:
        packed = pack_params(plist[0] if len(plist) == 1 else plist).reshape(-1, NP)
    x = np.array(np.broadcast_to(hover_state(p0) if x0 is None else np.asarray(x0, float),
                                 (*bshape, NX)), dtype=np.float64).reshape(n, NX)
    sensors = _IDEAL if sensors is None else sensors
    if vbat is None:
        vbat = p0.motor_map.vbat_nominal if p0.motor_map is not None else float("nan")
    n_ticks = int(round(duration * rate))
    dt = 1.0 / rate
    t_ticks = np.arange(n_ticks) * dt
    # ----- reference and disturbance schedules -------------------------------------------------
    if reference is None:
        reference = hold_reference(x[0, 0:3])
    ref_all = np.asarray(reference(t_ticks) if callable(reference) else reference, dtype=float)
    if ref_all.shape[0] != n_ticks or ref_all.shape[-1] != N_REF:
        raise ConfigError(f"reference must have shape ({n_ticks}, [batch,] {N_REF}), got {ref_all.shape}")
    ref_rows = np.ascontiguousarray(ref_all.reshape(n_ticks, -1, N_REF))
    dist = disturbance or Disturbance()
    if dist.is_static:
        d_all = dist.at(0.0).reshape(1, 1, NDIST)
    else:
        d_all = np.stack([dist.at(t) for t in t_ticks]).reshape(n_ticks, 1, NDIST)
    # ----- components --------------------------------------------------------------------------
    stepper = PlantStepper(packed, n, dt, int(round(ratio)) * int(rk4_substeps))
    rng = np.random.default_rng(seed) if not sensors.noiseless else None  # only noise uses it
    cfg = sensors.vector()
    noisy = not sensors.noiseless
    block = max(1, min(n_ticks + 1, (1 << 21) // (n * N_NOISE))) if noisy else 1
    if noise_ids is not None:
        noise_ids = np.ascontiguousarray(noise_ids, dtype=np.int64).reshape(-1)
        if noise_ids.shape != (n,) or (n and noise_ids.min() < 0) or seed is None or seed < 0:
            raise ConfigError(f"noise_ids needs {n} ids >= 0 and a seed >= 0")
        if engine == "loop" or not fusable:
            raise ConfigError("per-vehicle noise streams (noise_ids) need the fused engine")
        block = 1
    if noisy and noise_ids is not None:
        noise = np.empty((1, n, N_NOISE))
        counter_normals_batch(int(seed), noise_ids, 0, noise[0])
    else:
        noise = rng.standard_normal((block, n, N_NOISE)) if noisy else np.zeros((1, 1, N_NOISE))
    sf = np.ascontiguousarray(specific_force(x, x[:, 13:17], params=packed,
                                             dist=d_all[0, 0]).reshape(n, 3))
    meas = np.empty((n, N_MEAS))
    fill_measurement_kernel(x, sf, noise[0], cfg, vbat, meas)
    cs = _init_controller(controller, bshape, meas.reshape(*bshape, N_MEAS))
    cs2 = cs.reshape(n, -1)
    u = np.zeros((n, 4))
    w_cmd = u if controller.output == OUTPUT_ROTOR_SPEED else np.zeros((n, 4))
    kf = np.ascontiguousarray(packed[:, [P_KF1, P_KF2]])
    vmotor2thrust = np.asarray(p0.motor_map.vmotor2thrust if p0.motor_map else (0, 0, 0, 1.0), float)
    lim = limits.vector()
    status = np.zeros(n, dtype=np.int64)
    status_time = np.full(n, np.nan)
    prev = np.zeros((n, 2))
    prev[:, 0] = x[:, 5]
    # ----- logs --------------------------------------------------------------------------------
    n_log = (n_ticks + log_every - 1) // log_every if log_every > 0 else 0
    Lx = np.empty((n_log, n, NX))
    Lu = np.empty((n_log, n, 4))
    Lw = np.empty((n_log, n, 4))
    Lm = np.empty((n_log, n, N_MEAS))
    Lsf = np.empty((n_log, n, 3))
    Lc = np.empty((n_log, n, cs2.shape[1])) if record_ctrl and n_log else None
    Lidx = np.empty(n_log, dtype=np.int64)
    j = 0
    wall0 = _time.perf_counter()
    k_done = 0
    if fusable and engine != "loop":
        def draw():
            return rng.standard_normal((block, n, N_NOISE))

        k_done = _fused.run(controller, n_ticks=n_ticks, dt=dt, substeps=stepper.substeps, x=x,
                            cs=cs2, meas=meas, u=u, sf=sf, prev=prev, status=status,
                            status_time=status_time, packed=stepper.p, d_all=d_all,
                            ref_rows=ref_rows, noise=noise,
                            draw_noise=draw if noisy and noise_ids is None else None,
                            noise_ids=noise_ids if noisy else None, seed=seed or 0,
                            block=block, cfg=cfg, vbat=float(vbat), lim=lim,
                            log_every=int(log_every),
                            logs=(Lx, Lu, Lm, Lsf, Lc if Lc is not None else
                                  np.empty((0, n, cs2.shape[1]))),
                            stop_on_failure=stop_on_failure)
        j = (k_done + log_every - 1) // log_every if log_every > 0 else 0
        Lidx[:j] = np.arange(j) * log_every
        Lw[:j] = Lu[:j]
    else:
        for k in range(n_ticks):
            r_k = ref_rows[k]
            controller.step_inplace(cs, meas, r_k, u)
            if controller.output == OUTPUT_PWM:
                actuators.pwm_to_rotor_speed_kernel(u, vbat, vmotor2thrust, kf, w_cmd)
            if log_every and k % log_every == 0:
                Lidx[j] = k
                Lx[j] = x
                Lm[j] = meas
                Lsf[j] = stepper.sf if stepper.parallel else sf
                Lu[j] = u
                Lw[j] = w_cmd
                if Lc is not None:
                    Lc[j] = cs2
                j += 1
            d_k = d_all[k if d_all.shape[0] > 1 else 0]
            if noisy:
                b = (k + 1) % block
                if b == 0:
                    noise = rng.standard_normal((block, n, N_NOISE))
                z = noise[b]
            else:
                z = noise[0]
            if stepper.parallel:
                stepper.advance(x, w_cmd, d_k, True)
                running = _loop.check_status(x, prev, r_k, lim, (k + 1) * dt, status, status_time)
                fill_measurement_kernel(x, stepper.sf, z, cfg, vbat, meas)
            else:
                running = _loop.tick_serial(x, w_cmd, d_k, stepper.p, dt, stepper.substeps, sf, z,
                                            cfg, vbat, meas, prev, r_k, lim, (k + 1) * dt, status,
                                            status_time)
            k_done = k + 1
            if stop_on_failure and running == 0:
                break
    t_loop1 = _time.perf_counter()
    wall = t_loop1 - wall0
    idx = Lidx[:j]
    ctrl = {}
    if Lc is not None and j:
        hist = Lc[:j].reshape(j, *bshape, cs2.shape[1])
        ctrl = {k: np.asarray(v) for k, v in controller.log(hist).items()}

    def shp(a: np.ndarray, width: int) -> np.ndarray:
        return a[:j].reshape(j, *bshape, width)

    ref_log = ref_all[idx]
    d_log = d_all[idx, 0] if d_all.shape[0] > 1 else np.broadcast_to(d_all[0, 0], (j, NDIST)).copy()
    info = {"controller": getattr(controller, "name", type(controller).__name__),
            "vehicle": p0.name if len(plist) == 1 else [p.name for p in plist],
            "u_unit": "PWM ratio 0..65535" if controller.output == OUTPUT_PWM else "rad/s",
            "controller_rate_hz": rate, "plant_rate_hz": float(plant_rate_hz),
            "rk4_substeps": int(rk4_substeps), "duration_s": float(duration),
            "simulated_s": k_done * dt, "log_every": int(log_every), "seed": seed,
            "gravity": p0.gravity, "vbat": vbat, "wall_s": wall,
            "realtime_factor": (k_done * dt / wall) if wall > 0 else float("inf"),
            "batch_shape": list(bshape), "engine": "fused" if fusable and engine != "loop" else "loop", "sensors": dict(sensors.__dict__),
            "overall_status": ExitStatus(int(status.max())).name}
    res = SimResult(t=idx * dt, x=shp(Lx, NX), u=shp(Lu, 4), rotor_cmd=shp(Lw, 4), ref=ref_log,
                    meas=shp(Lm, N_MEAS), sf=shp(Lsf, 3), dist=d_log,
                    status=status.reshape(bshape), status_time=status_time.reshape(bshape),
                    x_final=x.reshape(*bshape, NX).copy(), ctrl=ctrl, info=info)
    # where the time of this call went [s] (wall clock): setup before the loop, the loop,
    # assembling the result (controller log decoding, reshapes, copies)
    info["setup_s"] = wall0 - t_setup0
    info["result_s"] = _time.perf_counter() - t_loop1
    return res
