"""`cfindi bench montecarlo`: the chunked Monte Carlo in process vs a Dask LocalCluster.

Same spec (thesis INDI 500 Hz + RK4 1 kHz, Crazyflie sensor noise, +-20 % parameters) run
(1) in this process with one numba thread, (2) in this process with every core (prange),
(3) on a LocalCluster of ``--mc-workers`` single-thread worker processes, or on the scheduler at
``--mc-address`` (cluster start-up and the workers' kernel loading are timed separately, not in
the run). Figures: wall time, vehicle-steps/s (1 kHz plant steps), raw and with the
machine stalls seen by cfindi.bench.stalls left out, and the scaling efficiency
dask / (workers x one-thread in-process). The three runs must give identical per-vehicle
results (checked). Progress per execution goes to stderr; the CPU seconds, the peak memory of
this process and of every worker and the estimated wall time of the full N = 10^6 x 10 s case at
the measured rate are reported. Default N = 10^6 x 10 s: about 40-80 min per execution on free
cores of this VM, hours under load (`bench all` uses N = 20 000 unless ``--mc-n`` is given): use
``--mc-n``/``--mc-duration`` for a shorter run (docs/core-plant-sim.md has measured ones);
``--mc-smoke`` (tests, CI) also shortens the stall probes' wait and marks the report ``"smoke"``.
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import time

import numpy as np


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of this benchmark (prefixed ``--mc-``)."""
    p.add_argument("--mc-n", type=int, default=1_000_000, help="Monte Carlo vehicles")
    p.add_argument("--mc-duration", type=float, default=10.0, help="simulated seconds each")
    p.add_argument("--mc-chunk", type=int, default=5000, help="vehicles per chunk")
    p.add_argument("--mc-workers", type=int, default=2, help="LocalCluster worker processes")
    p.add_argument("--mc-address", default=None, help="existing Dask scheduler instead")
    p.add_argument("--mc-smoke", action="store_true",
                   help="smoke use (tests, CI) of a tiny case: each run's stall probes end 0.5 s "
                        "instead of 10 s after its expected end (waiting for them dominates a "
                        "tiny case); checks the report's structure, its figures mean nothing")


FULL_N, FULL_DURATION = 1_000_000, 10.0  #: the issue-16 case (1e10 plant steps)


def _progress(name: str, t0: float):
    """stderr progress line of one execution: chunks done, elapsed, estimated remaining time."""
    def show(done: int, total: int) -> None:
        el = time.monotonic() - t0
        eta = el / done * (total - done) if done else float("nan")
        sys.stderr.write(f"\rmontecarlo {name}: {done}/{total} chunks, {el:.0f} s, "
                         f"~{eta:.0f} s left ")
        if done == total:
            sys.stderr.write("\n")
        sys.stderr.flush()
    return show


def _peak_rss_mb() -> float:
    """Peak resident memory of this process so far [MB] (ru_maxrss is in kB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _cpu_s(client=None) -> float:
    """CPU seconds used so far by this process, or (``client``) summed over the Dask workers."""
    if client is None:
        return time.process_time()
    return float(sum(client.run(time.process_time).values()))


def run(args: argparse.Namespace) -> dict:
    """Run the three Monte Carlo executions and return JSON-ready figures."""
    import numba

    from cfindi.bench import stalls
    from cfindi.bench.sim import _stall_in
    from cfindi.params import load_vehicle
    from cfindi.sim import montecarlo as mc

    quick = bool(getattr(args, "quick", False))
    n = 2000 if quick else int(getattr(args, "mc_n", 1_000_000))
    if getattr(args, "name", None) == "all" and n == 1_000_000:
        n = 20_000  # `cfindi bench all` must stay minutes, not hours (ask for --mc-n explicitly)
    dur = 2.0 if quick else float(getattr(args, "mc_duration", 10.0))
    chunk = 500 if quick else int(getattr(args, "mc_chunk", 5000))
    workers = int(getattr(args, "mc_workers", 2))
    address = getattr(args, "mc_address", None)
    smoke = bool(getattr(args, "mc_smoke", False))
    slack = 0.5 if smoke else 10.0  # stall probes outlast a run's estimate by this [s]
    spec = mc.MonteCarloSpec(load_vehicle("thesis"), n=n, duration=dur)
    load_before = os.getloadavg()[0]
    mc.warm_up()
    steps = n * round(dur * spec.plant_rate_hz)
    # stall probes per run, sized from the previous run (first: a one-chunk run scaled up);
    # a run that outlasts its probes is corrected only for the probed part (conservative)
    t = time.perf_counter()
    mc.run(mc.MonteCarloSpec(spec.vehicle, n=min(n, chunk), duration=dur), chunk=chunk)
    est = (time.perf_counter() - t) * max(1.0, n / min(n, chunk))
    runs = {}
    threads = numba.get_num_threads()
    for name, kw, nth in (("in_process_1_thread", {"dask": False}, 1),
                          ("in_process_all_threads", {"dask": False}, threads),
                          ("dask", {"dask": address if address else True, "workers": workers},
                           threads)):
        numba.set_num_threads(nth)
        client = cluster = None
        if name == "dask":  # cluster start-up timed on its own, not in the run
            from distributed import Client

            from cfindi.sim import montecarlo_dask as md

            c0 = time.monotonic()
            cluster = None if address else md.local_cluster(workers)
            client = Client(address or cluster)
            client.wait_for_workers(1 if address else workers, timeout=120)
            client.run(mc.warm_up)  # every worker loads the numba cache before the clock starts
            start_s = time.monotonic() - c0
        probes = stalls.start_probe(est * 1.3 + slack)
        cpu0 = _cpu_s(client)
        t0 = time.monotonic()
        res, info = mc.run(spec, chunk=chunk, client=client, progress=_progress(name, t0), **kw)
        t1 = time.monotonic()
        info["cpu_s"] = _cpu_s(client) - cpu0
        info["peak_rss_mb"] = _peak_rss_mb()
        if client is not None:
            info["cluster_start_and_warm_up_s"] = start_s
            info["worker_peak_rss_mb"] = sorted(client.run(_peak_rss_mb).values())
            client.close()
            if cluster is not None:
                cluster.close()
        runs[name] = (t0, t1, res, info, stalls.read_report(probes, timeout=est * 1.3 + 60.0))
        est = t1 - t0
    numba.set_num_threads(threads)
    out: dict = {"n": n, "duration_s": dur, "chunk": chunk, "vehicle_steps": float(steps),
                 "load_average_before": load_before, "numba_threads": threads,
                 **({"smoke": "--mc-smoke: short stall probes, the figures are not meaningful"}
                    if smoke else {}),
                 "what": "thesis INDI 500 Hz + RK4 1 kHz float64, Crazyflie sensor noise, "
                         "+-20 % mass/inertia/thrust; counted in 1 kHz plant steps"}
    full_steps = FULL_N * round(FULL_DURATION * spec.plant_rate_hz)
    out["full_case"] = {"n": FULL_N, "duration_s": FULL_DURATION,
                        "vehicle_steps": float(full_steps),
                        "estimate": "from each execution's measured rate (wall time scales with "
                                    "vehicle-steps: chunks are independent)"}
    out["memory"] = {"max_batch_per_simulate": mc.MAX_BATCH,
                     "what": "a chunk runs in simulate() calls of at most max_batch vehicles, so "
                             "a worker's memory does not grow with the chunk or with n; the "
                             "driver holds 8 float64 per vehicle (64 MB for 1e6)"}
    base = runs["in_process_1_thread"][2]
    for name, (t0, t1, res, info, rep) in runs.items():
        wall = t1 - t0
        stall = _stall_in(t0, t1, rep)
        out[name] = {"wall_s": wall, "vehicle_steps_per_s": steps / wall,
                     "stall_s": stall,
                     "vehicle_steps_per_s_stall_corrected": steps / max(wall - stall, 1e-9),
                     "identical_to_in_process": all(np.array_equal(res[k], base[k], equal_nan=True)
                                                    for k in base),
                     "executor": info.get("executor"), "workers": info.get("workers"),
                     "cluster_start_and_warm_up_s": info.get("cluster_start_and_warm_up_s"),
                     "cpu_s": info["cpu_s"],
                     # per CPU-second of the processes that simulated (this one / the workers):
                     # what the code does per core whatever else runs on the machine
                     "vehicle_steps_per_cpu_s": steps / max(info["cpu_s"], 1e-9),
                     "peak_rss_mb_this_process": info["peak_rss_mb"],
                     "worker_peak_rss_mb": info.get("worker_peak_rss_mb"),
                     # the N = 1e6 x 10 s case at this run's rate (raw and stall-corrected)
                     "estimated_full_case_wall_s": full_steps * wall / steps,
                     "estimated_full_case_wall_s_stall_corrected":
                         full_steps * max(wall - stall, 1e-9) / steps}
    one = out["in_process_1_thread"]["vehicle_steps_per_s"]
    k = out["dask"]["workers"] or workers
    out["scaling_efficiency"] = out["dask"]["vehicle_steps_per_s"] / (k * one)
    out["scaling_efficiency_stall_corrected"] = (
        out["dask"]["vehicle_steps_per_s_stall_corrected"]
        / (k * out["in_process_1_thread"]["vehicle_steps_per_s_stall_corrected"]))
    # CPU-time basis: 1.0 = the workers spend no more CPU per vehicle-step than one thread in
    # process (Dask's serialisation/scheduling overhead and worker imports are what lowers it)
    out["cpu_efficiency"] = (out["dask"]["vehicle_steps_per_cpu_s"]
                             / out["in_process_1_thread"]["vehicle_steps_per_cpu_s"])
    out["stalls"] = {name: r[4].summary() for name, r in runs.items()}
    out["load_average_after"] = os.getloadavg()[0]
    return out
