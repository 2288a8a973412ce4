"""`cfindi bench sim`: simulator speed and accuracy, each figure next to its target (docs/core-plant-sim.md).

* ``realtime_factor_single``: one vehicle closed loop (thesis INDI at 500 Hz, plant RK4 at 1 kHz,
  ideal sensors, no logging), simulated time / wall time over ``--sim-duration`` seconds of a
  1 m x step; best of ``--sim-repeats`` runs (first compile excluded). Target >= 100.
  Also reported: the same with full logging and with Crazyflie sensor noise.
* ``vehicle_steps_per_s``: plant-only batched RK4 steps (1 kHz step, one kernel call advances
  all N vehicles by 1 ms) for N = 100, 1000, 10000 (wall clock best/median over 5 windows, and
  per CPU-second of this process, which does not depend on what else runs), the parallel kernel at
  N = 10000, and closed loop (controller + plant, counted in 1 kHz plant steps). Target >= 3e6 at
  N = 10000.
* ``fused_vs_loop``: the fused compiled loop (``simulate(engine="fused")``) against
  the per-tick loop of the previous implementation (``engine="loop"``) in the same run, both
  timed end to end (whole ``simulate()`` call): one vehicle with logging at 500 Hz (target
  >= 1000x real time) and N = ``--sim-big`` (default 10 000) closed loop without logging
  (target >= 5e6 vehicle-steps/s, 1 kHz plant steps). Runs repeat for a wall-time window with
  one stall probe per CPU (cfindi/bench/stalls.py); each figure is given raw and with the
  paused time inside each run left out (the least-paused CPU's probe gaps: conservative), as
  best and median, and per CPU-second of this process (summed over its threads: what one core
  does, whatever else runs).
* ``accuracy``: max position error over a 1 m x step (controller at 500 Hz, identical command
  sequence) of the 1 kHz RK4 plant vs a reference plant at 64 kHz (RK4, 64 substeps per ms).
``--sim-smoke`` (tests, CI) runs every part with the shortest runs and windows and marks the
report ``"smoke"``: structure only; the figures of a run without it are unchanged.
All timings are wall-clock (time.perf_counter) on this machine; other processes share the 2 cores,
so the figures are noisy (the machine load average is reported).
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from cfindi.control.base import OUTPUT_ROTOR_SPEED
from cfindi.dynamics.plant import PlantStepper
from cfindi.dynamics.sensors import SensorConfig
from cfindi.dynamics.state import NDIST, hover_state
from cfindi.params import load_vehicle
from cfindi.sim import simulate
from cfindi.sim.scenarios import make_controller, step_reference

TARGET_RTF = 100.0
TARGET_VSPS = 3e6
TARGET_RTF_FUSED = 1000.0   #: one vehicle with logging at 500 Hz
TARGET_VSPS_FUSED = 5e6     #: N = 10 000 closed loop


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of this benchmark (prefixed ``--sim-``)."""
    p.add_argument("--sim-duration", type=float, default=20.0, help="simulated seconds per run")
    p.add_argument("--sim-repeats", type=int, default=3, help="runs per figure (best is kept)")
    p.add_argument("--sim-vehicle", default="cf21", help="vehicle of the benchmark")
    p.add_argument("--sim-sizes", default="100,1000,10000",
                   help="comma-separated batch sizes for vehicle-steps/s")
    p.add_argument("--sim-big", type=int, default=10000,
                   help="batch size of the fused-vs-loop closed-loop figure")
    p.add_argument("--sim-smoke", action="store_true",
                   help="smoke use (tests, CI): every figure from the shortest runs and timing "
                        "windows (0.5 s runs, 50 ms plant windows, minimum run counts, short "
                        "stall probes); checks the report's structure, its figures mean nothing")


class _Replay:
    """Replays a recorded rotor-speed command sequence (accuracy reference run)."""

    name = "replay"
    output = OUTPUT_ROTOR_SPEED
    rate_hz = 500.0
    n_state = 1

    def __init__(self, u: np.ndarray) -> None:
        self.u = u
        self.k = 0

    def init(self, batch_shape=()):
        self.k = 0
        return np.zeros((*batch_shape, 1))

    def step_inplace(self, state, meas, ref, u_out):
        u_out[...] = self.u[min(self.k, len(self.u) - 1)]
        self.k += 1

    def log(self, state):
        return {}


def _rtf(vehicle, duration, repeats, **kw) -> float:
    best = 0.0
    ref = step_reference(((1.0, 1.0),))
    for _ in range(repeats):
        ctrl = make_controller("thesis", vehicle)
        r = simulate(ctrl, vehicle, duration=duration, reference=ref,
                     x0=hover_state(vehicle, (0, 0, -1.0)), **kw)
        best = max(best, r.info["realtime_factor"])
    return best


def _plant_vsps(vehicle, n: int, seconds: float, windows: int = 5,
                parallel: bool | None = None) -> dict:
    """Best and median vehicle-steps/s over ``windows`` timing windows of ``seconds``/windows."""
    x = hover_state(vehicle, (0, 0, -1.0), batch=n)
    u = np.ascontiguousarray(x[:, 13:17] * 1.001)
    d = np.zeros((1, NDIST))
    st = PlantStepper(vehicle, n, 1e-3, 1, parallel=parallel)
    st.advance(x, u, d, False)  # compile / warm up
    rates = []
    cpu_rates = []
    for _ in range(windows):
        steps = 0
        t0 = time.perf_counter()
        c0 = time.process_time()
        while True:
            for _ in range(5):
                st.advance(x, u, d, False)
            steps += 5
            el = time.perf_counter() - t0
            if el > seconds / windows:
                break
        rates.append(steps * n / el)
        cpu_rates.append(steps * n / max(time.process_time() - c0, 1e-9))
    if not np.all(np.isfinite(x)):
        raise RuntimeError("benchmark state became non-finite")
    return {"best": float(max(rates)), "median": float(np.median(rates)),
            "per_cpu_second_best": float(max(cpu_rates)), "parallel_kernel": st.parallel}


def _closed_loop_vsps(vehicle, n: int, duration: float) -> float:
    ctrl = make_controller("thesis", vehicle)
    x0 = hover_state(vehicle, (0, 0, -1.0))
    kw = dict(reference=step_reference(((1.0, 1.0),)), x0=x0, batch=n, log_every=0,
              record_ctrl=False)
    simulate(ctrl, vehicle, duration=0.02, **kw)  # warm-up (loads every specialisation)
    r = simulate(ctrl, vehicle, duration=duration, **kw)
    wall = r.info["wall_s"]
    return r.info["simulated_s"] * r.info["plant_rate_hz"] * n / wall


def _stall_in(t0: float, t1: float, rep) -> float:
    """Paused time inside [t0, t1] to leave out: the least-paused CPU's probe gaps (we do not know
    which CPU ran the loop; the merged gaps of all CPUs would over-correct)."""
    from cfindi.bench import stalls

    per_cpu = [stalls.overlap_time(t0, t1, g) for g in rep.by_cpu.values()] or [0.0]
    return min(min(per_cpu), 0.9 * (t1 - t0))


def _windowed(fn, window_s: float, min_runs: int, probe_slack_s: float = 1.0) -> dict:
    """Repeat ``fn() -> amount`` for ``window_s`` (at least ``min_runs`` times) under stall
    probes (running ``probe_slack_s`` [s] past the expected end); rates amount / wall, raw and
    with the probe gaps inside each run left out."""
    from cfindi.bench import stalls

    t0 = time.monotonic()
    fn()  # warm-up (kernel loading) and run-length estimate, not counted
    one = time.monotonic() - t0
    probes = stalls.start_probe(window_s + (min_runs + 1) * one + probe_slack_s)
    runs = []
    t_end = time.monotonic() + window_s
    cpu = []
    while len(runs) < min_runs or time.monotonic() < t_end:
        c0 = time.process_time()
        t0 = time.monotonic()
        amount = fn()
        runs.append((t0, time.monotonic(), amount))
        cpu.append(amount / max(time.process_time() - c0, 1e-9))
    rep = stalls.read_report(probes, timeout=window_s + (min_runs + 1) * one + 30.0)
    raw = [a / (t1 - t0) for t0, t1, a in runs]
    cor = [a / (t1 - t0 - _stall_in(t0, t1, rep)) for t0, t1, a in runs]
    return {"best": float(max(raw)), "median": float(np.median(raw)),
            "stall_corrected_best": float(max(cor)), "stall_corrected_median": float(np.median(cor)),
            "per_cpu_second_best": float(max(cpu)), "runs": len(runs), "stalls": rep.summary()}


def _fused_vs_loop(vehicle, duration: float, big: int, window_s: float,
                   probe_slack_s: float = 1.0, batch_s: float = 1.0) -> dict:
    ref = step_reference(((1.0, 1.0),))
    x0 = hover_state(vehicle, (0, 0, -1.0))

    ctrl = make_controller("thesis", vehicle)

    def single(engine):
        def fn():
            r = simulate(ctrl, vehicle, duration=duration,
                         reference=ref, x0=x0, engine=engine)
            return r.info["simulated_s"]
        return fn

    def batch(engine, dur):
        def fn():
            r = simulate(ctrl, vehicle, duration=dur, reference=ref,
                         x0=x0, batch=big, log_every=0, record_ctrl=False, engine=engine)
            return r.info["simulated_s"] * r.info["plant_rate_hz"] * big
        return fn

    out: dict = {"timing": "whole simulate() call (setup, loop, result), wall clock"}
    s = {e: _windowed(single(e), window_s, 3, probe_slack_s) for e in ("fused", "loop")}
    out["single_logged_realtime_factor"] = {
        **s, "target": TARGET_RTF_FUSED, "meets_best": s["fused"]["best"] >= TARGET_RTF_FUSED,
        "speedup_median": s["fused"]["median"] / s["loop"]["median"], "duration_s": duration,
        "what": "1 vehicle, thesis INDI 500 Hz, RK4 1 kHz, float64, ideal sensors, every "
                "tick logged (state, measurement, command, controller state)"}
    b = {"fused": _windowed(batch("fused", batch_s), window_s, 2, probe_slack_s),
         "loop": _windowed(batch("loop", 0.4 * batch_s), window_s, 2, probe_slack_s)}
    out[f"closed_loop_vehicle_steps_per_s_{big}"] = {
        **b, "target": TARGET_VSPS_FUSED, "meets_best": b["fused"]["best"] >= TARGET_VSPS_FUSED,
        "speedup_median": b["fused"]["median"] / b["loop"]["median"],
        "what": f"N = {big}, thesis INDI + RK4 1 kHz, no logging, counted in 1 kHz plant steps"}
    return out


def _profile_single(vehicle, duration: float, repeats: int) -> dict:
    """Where a single-vehicle fused run's time goes: CPU time per 2 ms tick with full logging,
    without the controller-state log and without any log (best of ``repeats``, interleaved),
    and the whole call split into setup / compiled loop / result assembly (wall, best run)."""
    ref = step_reference(((1.0, 1.0),))
    x0 = hover_state(vehicle, (0, 0, -1.0))
    ctrl = make_controller("thesis", vehicle)
    cfgs = {"logged": {}, "no_controller_log": {"record_ctrl": False},
            "no_log": {"log_every": 0, "record_ctrl": False}}
    cpu = {k: float("inf") for k in cfgs}
    split: dict = {}
    for _ in range(max(1, repeats)):
        for name, kw in cfgs.items():
            c0, t0 = time.process_time(), time.perf_counter()
            r = simulate(ctrl, vehicle, duration=duration, reference=ref, x0=x0, **kw)
            c, w = time.process_time() - c0, time.perf_counter() - t0
            if name == "logged" and c < cpu[name]:
                split = {"whole_s": w, "setup_s": r.info["setup_s"], "loop_s": r.info["wall_s"],
                         "result_s": r.info["result_s"]}
            cpu[name] = min(cpu[name], c)
    ticks = duration * 500.0
    us = {k: v / ticks * 1e6 for k, v in cpu.items()}
    whole = split["whole_s"]
    return {"cpu_us_per_tick": us,
            "realtime_factor_per_cpu_s": {k: duration / v for k, v in cpu.items()},
            "logging_fraction_of_cpu": 1.0 - us["no_log"] / us["logged"],
            "controller_log_fraction_of_cpu": 1.0 - us["no_controller_log"] / us["logged"],
            "whole_call_split_s": split,
            "python_overhead_fraction": (whole - split["loop_s"]) / whole,
            "result_assembly_fraction": split["result_s"] / whole,
            "duration_s": duration,
            "what": "fused engine, 1 vehicle, thesis INDI 500 Hz + RK4 1 kHz; per-tick CPU "
                    "(time.process_time) is what the code costs whatever else runs"}


def _accuracy(vehicle, duration: float) -> dict:
    ctrl = make_controller("thesis", vehicle)
    ref = step_reference(((1.0, 1.0),))
    x0 = hover_state(vehicle, (0, 0, -1.0))
    base = simulate(ctrl, vehicle, duration=duration, reference=ref, x0=x0)
    fine = simulate(_Replay(base.u), vehicle, duration=duration, reference=ref, x0=x0,
                    rk4_substeps=64)
    coarse = simulate(_Replay(base.u), vehicle, duration=duration, reference=ref, x0=x0)
    err = np.linalg.norm(coarse.pos - fine.pos, axis=-1)
    return {"max_position_error_m": float(err.max()),
            "final_position_error_m": float(err[-1]),
            "replay_matches_closed_loop_m": float(np.max(np.abs(coarse.pos - base.pos))),
            "reference": "same command sequence, RK4 at 64 kHz (64 substeps per 1 ms step)",
            "duration_s": duration, "target": "1 kHz RK4 (this is its accuracy)"}


def run(args: argparse.Namespace) -> dict:
    """Run the simulator benchmark and return JSON-ready figures."""
    quick = bool(getattr(args, "quick", False))
    smoke = bool(getattr(args, "sim_smoke", False))
    duration = 5.0 if quick else float(getattr(args, "sim_duration", 20.0))
    repeats = 1 if quick else int(getattr(args, "sim_repeats", 3))
    if smoke:  # structure only (tests/CI): the shortest runs and windows
        duration, repeats = 0.5, 1
    vehicle = load_vehicle(getattr(args, "sim_vehicle", "cf21"))
    _rtf(vehicle, 0.2, 1)  # compile everything once
    out: dict = {"vehicle": vehicle.name, "controller": "thesis-indi 500 Hz",
                 "plant": "RK4 1 kHz", "load_average_before": os.getloadavg()[0]}
    if smoke:
        out["smoke"] = "--sim-smoke: shortest runs and windows, the figures are not meaningful"
    rtf = _rtf(vehicle, duration, repeats, log_every=0, record_ctrl=False)
    out["realtime_factor_single"] = {"value": rtf, "target": TARGET_RTF, "meets": rtf >= TARGET_RTF,
                                     "duration_s": duration}
    out["realtime_factor_single_logged"] = _rtf(vehicle, duration, repeats)
    out["realtime_factor_single_noisy_logged"] = _rtf(vehicle, duration, repeats,
                                                      sensors=SensorConfig.crazyflie())
    plant_s = 0.05 if smoke else 0.5 if quick else 2.0
    closed_s = 0.05 if smoke else 0.5 if quick else 2.0
    vs = {}
    sizes = [int(v) for v in str(getattr(args, "sim_sizes", "100,1000,10000")).split(",") if v]
    for n in sizes:
        v = _plant_vsps(vehicle, n, plant_s)
        vs[str(n)] = {"plant_only": v, "closed_loop": _closed_loop_vsps(vehicle, n, closed_s)}
    big = str(max(sizes))
    vs[big]["plant_only_parallel_kernel"] = _plant_vsps(vehicle, max(sizes), plant_s, parallel=True)
    if big == "10000":
        vs[big]["target"] = TARGET_VSPS
        vs[big]["meets_best"] = vs[big]["plant_only"]["best"] >= TARGET_VSPS
        vs[big]["meets_median"] = vs[big]["plant_only"]["median"] >= TARGET_VSPS
    out["vehicle_steps_per_s"] = vs
    if smoke:
        fl = dict(duration=0.5, window_s=0.0, probe_slack_s=0.1, batch_s=0.25)
    else:
        fl = dict(duration=2.0 if quick else duration, window_s=0.5 if quick else 8.0)
    out["fused_vs_loop"] = _fused_vs_loop(vehicle, big=int(getattr(args, "sim_big", 10000)), **fl)
    out["profile_single"] = _profile_single(vehicle, 0.5 if smoke else 2.0 if quick else 10.0,
                                            2 if quick or smoke else 5)
    out["accuracy"] = _accuracy(vehicle, 3.0 if quick else 10.0)
    out["load_average_after"] = os.getloadavg()[0]
    try:
        import numba

        out["numba_threading_layer"] = numba.threading_layer()
        out["omp_wait_policy"] = os.environ.get("OMP_WAIT_POLICY")  # cfindi.sim sets PASSIVE
        out["numba_threads"] = numba.get_num_threads()
    except ValueError:
        out["numba_threading_layer"] = None
    return out
