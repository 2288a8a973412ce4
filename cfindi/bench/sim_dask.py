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
``--mc-runs`` picks the executions (and their order), ``--mc-baseline-n`` gives the one-thread
execution fewer vehicles (the first ones of the same spec, so its results are still compared),
``--mc-json-dir`` writes each execution's JSON as it ends and a progress JSON after every chunk
(a run cut off mid-way still yields its finished executions and the rate of the finished chunks).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

from cfindi.errors import ConfigError

#: the executions, in their default order
RUNS = ("in_process_1_thread", "in_process_all_threads", "dask")
_ALIASES = {"one_thread": RUNS[0], "1_thread": RUNS[0], "all_threads": RUNS[1], "dask": RUNS[2],
            **{r: r for r in RUNS}}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of this benchmark (prefixed ``--mc-``)."""
    p.add_argument("--mc-n", type=int, default=1_000_000, help="Monte Carlo vehicles")
    p.add_argument("--mc-duration", type=float, default=10.0, help="simulated seconds each")
    p.add_argument("--mc-chunk", type=int, default=5000, help="vehicles per chunk")
    p.add_argument("--mc-workers", type=int, default=2, help="LocalCluster worker processes")
    p.add_argument("--mc-address", default=None, help="existing Dask scheduler instead")
    p.add_argument("--mc-runs", default="all",
                   help="executions to run, in this order, comma-separated: one_thread, "
                        "all_threads, dask (or their report names); default all three")
    p.add_argument("--mc-baseline-n", type=int, default=None,
                   help="vehicles of the one-thread execution (default --mc-n): a shorter "
                        "baseline run, reported as such")
    p.add_argument("--mc-json-dir", default=None,
                   help="write montecarlo_<execution>.json as each execution ends and "
                        "montecarlo_<execution>.progress.json after every chunk")
    p.add_argument("--mc-smoke", action="store_true",
                   help="smoke use (tests, CI) of a tiny case: each run's stall probes end 0.5 s "
                        "instead of 10 s after its expected end (waiting for them dominates a "
                        "tiny case); checks the report's structure, its figures mean nothing")


FULL_N, FULL_DURATION = 1_000_000, 10.0  #: the issue-16 case (1e10 plant steps)


def parse_runs(text: str) -> list[str]:
    """``--mc-runs`` -> execution names (report keys), in the given order, no repeats."""
    if text.strip() == "all":
        return list(RUNS)
    names = [w.strip() for w in text.split(",") if w.strip()]
    bad = [w for w in names if w not in _ALIASES]
    if bad or not names:
        raise ConfigError(f"--mc-runs: unknown execution(s) {bad or text!r}; choose from "
                          f"{', '.join(sorted(_ALIASES))} or 'all'")
    out = [_ALIASES[w] for w in names]
    if len(set(out)) != len(out):
        raise ConfigError(f"--mc-runs names an execution twice: {text!r}")
    return out


def _write_json(path: Path | None, data: dict) -> None:
    if path is None:
        return
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=float) + "\n", encoding="utf-8")
    tmp.replace(path)  # a reader never sees half a file


def _progress(name: str, t0: float, cpu, n: int, chunk: int, steps_per_vehicle: int,
              path: Path | None):
    """Progress of one execution after each chunk: a stderr line (chunks done, elapsed,
    estimated time left) and, with ``path``, a JSON file with the finished chunks' rates."""
    cpu0 = cpu()
    tty = sys.stderr.isatty()

    def show(done: int, total: int) -> None:
        el = time.monotonic() - t0
        eta = el / done * (total - done) if done else float("nan")
        lead, end = ("\r", " ") if tty else ("", "\n")  # a log file gets one line per chunk
        sys.stderr.write(f"{lead}montecarlo {name}: {done}/{total} chunks, {el:.0f} s, "
                         f"~{eta:.0f} s left{end}")
        if done == total and tty:
            sys.stderr.write("\n")
        sys.stderr.flush()
        if path is not None:
            c = cpu() - cpu0
            steps = min(n, done * chunk) * steps_per_vehicle  # all chunks but the last are full
            _write_json(path, {
                "execution": name, "chunks_done": done, "chunks": total,
                "vehicles_done": min(n, done * chunk), "vehicle_steps_done": float(steps),
                "wall_s": el, "cpu_s": c, "vehicle_steps_per_s": steps / max(el, 1e-9),
                "vehicle_steps_per_cpu_s": steps / max(c, 1e-9), "utc": time.strftime(
                    "%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "load_average": os.getloadavg()[0],
                "note": "finished chunks only; CPU-s also counts chunks in flight (Dask), so "
                        "the per-CPU rate of a cut-off execution is a slight underestimate"})
    return show


def _peak_rss_mb() -> float:
    """Peak resident memory of this process so far [MB] (ru_maxrss is in kB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _cpu_s(client=None) -> float:
    """CPU seconds used so far by this process, or (``client``) summed over the Dask workers."""
    if client is None:
        return time.process_time()
    return float(sum(client.run(time.process_time).values()))


def _execute(name: str, spec, *, chunk: int, workers: int, address: str | None, threads: int,
             slack: float, json_dir: Path | None) -> tuple:
    """One execution of ``spec``: (t0, t1, per-vehicle results, info, stall report)."""
    import numba

    from cfindi.bench import stalls
    from cfindi.sim import montecarlo as mc

    numba.set_num_threads(1 if name == RUNS[0] else threads)
    client = cluster = None
    kw: dict = {"dask": False}
    if name == "dask":  # cluster start-up timed on its own, not in the run
        from distributed import Client

        from cfindi.sim import montecarlo_dask as md

        c0 = time.monotonic()
        cluster = None if address else md.local_cluster(workers)
        client = Client(address or cluster)
        client.wait_for_workers(1 if address else workers, timeout=120)
        client.run(mc.warm_up)  # every worker loads the numba cache before the clock starts
        start_s = time.monotonic() - c0
        kw = {"dask": address if address else True, "workers": workers}
    probes: list = []
    try:
        probes = stalls.start_probe(24 * 3600.0)  # ended when the execution ends
        cpu0 = _cpu_s(client)
        t0 = time.monotonic()
        show = _progress(name, t0, lambda: _cpu_s(client), spec.n, chunk,
                         round(spec.duration * spec.plant_rate_hz),
                         json_dir / f"montecarlo_{name}.progress.json" if json_dir else None)
        res, info = mc.run(spec, chunk=chunk, client=client, progress=show, **kw)
        t1 = time.monotonic()
        info["cpu_s"] = _cpu_s(client) - cpu0
        if slack < 1.0:  # smoke: the probes' 1 ms loop must have started before they stop
            time.sleep(slack)
        rep = stalls.stop_probes(probes, timeout=30.0)
        probes = []
        info["peak_rss_mb"] = _peak_rss_mb()
        if client is not None:
            info["cluster_start_and_warm_up_s"] = start_s
            info["worker_peak_rss_mb"] = sorted(client.run(_peak_rss_mb).values())
    finally:
        if probes:  # the execution failed or was interrupted: no probe may outlive it
            stalls.stop_probes(probes, timeout=5.0)
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    return t0, t1, res, info, rep


def _figures(name: str, spec, run_, ref: tuple[str, dict] | None) -> dict:
    """JSON figures of one finished execution (``ref``: (name, results) to compare with)."""
    from cfindi.bench.sim import _stall_in

    t0, t1, res, info, rep = run_
    steps = spec.n * round(spec.duration * spec.plant_rate_hz)
    full_steps = FULL_N * round(FULL_DURATION * spec.plant_rate_hz)
    wall = t1 - t0
    stall = _stall_in(t0, t1, rep)
    same, m = True, spec.n
    if ref is not None:  # the first vehicles of the same spec are the same vehicles
        m = min(spec.n, len(ref[1]["status"]))
        same = all(np.array_equal(res[k][:m], ref[1][k][:m], equal_nan=True) for k in res)
    return {"n": spec.n, "vehicle_steps": float(steps), "wall_s": wall,
            "vehicle_steps_per_s": steps / wall, "stall_s": stall,
            "vehicle_steps_per_s_stall_corrected": steps / max(wall - stall, 1e-9),
            "identical_to_in_process": same,
            "compared_with": None if ref is None else ref[0], "vehicles_compared": m,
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
                full_steps * max(wall - stall, 1e-9) / steps,
            "stalls": rep.summary(), "utc_start_end": [_utc(t0), _utc(t1)]}


def _utc(t_mono: float) -> str:
    """UTC clock time of a time.monotonic() reading."""
    return time.strftime("%H:%M:%S", time.gmtime(time.time() - time.monotonic() + t_mono))


def run(args: argparse.Namespace) -> dict:
    """Run the chosen Monte Carlo executions and return JSON-ready figures."""
    import numba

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
    names = parse_runs(getattr(args, "mc_runs", "all") or "all")
    base_n = getattr(args, "mc_baseline_n", None)
    base_n = n if base_n is None else int(base_n)
    if not 1 <= base_n <= n:
        raise ConfigError(f"--mc-baseline-n must be in 1..{n} (--mc-n), got {base_n}")
    json_dir = getattr(args, "mc_json_dir", None)
    json_dir = Path(json_dir) if json_dir else None
    if json_dir is not None:
        json_dir.mkdir(parents=True, exist_ok=True)
    spec = mc.MonteCarloSpec(load_vehicle("thesis"), n=n, duration=dur)
    load_before = os.getloadavg()[0]
    mc.warm_up()
    threads = numba.get_num_threads()
    out: dict = {"n": n, "duration_s": dur, "chunk": chunk,
                 "vehicle_steps": float(n * round(dur * spec.plant_rate_hz)),
                 "executions": names, "load_average_before": load_before,
                 "numba_threads": threads,
                 **({"smoke": "--mc-smoke: short stall probes, the figures are not meaningful"}
                    if smoke else {}),
                 "what": "thesis INDI 500 Hz + RK4 1 kHz float64, Crazyflie sensor noise, "
                         "+-20 % mass/inertia/thrust; counted in 1 kHz plant steps"}
    if base_n < n and RUNS[0] in names:
        out["baseline_note"] = (f"the one-thread execution ran the first {base_n} of the {n} "
                                f"vehicles (same spec and seed); its rates are per vehicle-step")
    out["full_case"] = {"n": FULL_N, "duration_s": FULL_DURATION,
                        "vehicle_steps": float(FULL_N * round(FULL_DURATION * spec.plant_rate_hz)),
                        "estimate": "from each execution's measured rate (wall time scales with "
                                    "vehicle-steps: chunks are independent)"}
    out["memory"] = {"max_batch_per_simulate": mc.MAX_BATCH,
                     "what": "a chunk runs in simulate() calls of at most max_batch vehicles, so "
                             "a worker's memory does not grow with the chunk or with n; the "
                             "driver holds 8 float64 per vehicle (64 MB for 1e6)"}
    ref = None
    for name in names:
        s = mc.MonteCarloSpec(spec.vehicle, n=base_n, duration=dur) if name == RUNS[0] else spec
        r = _execute(name, s, chunk=chunk, workers=workers, address=address, threads=threads,
                     slack=0.5 if smoke else 10.0, json_dir=json_dir)
        out[name] = _figures(name, s, r, ref)
        _write_json(json_dir / f"montecarlo_{name}.json" if json_dir else None,
                    {"spec": {k: out[k] for k in ("duration_s", "chunk", "what")}, **out[name]})
        if ref is None:  # every execution is compared with the first one
            ref = (name, r[2])
    numba.set_num_threads(threads)
    out.update(_efficiency(out, workers))
    out["load_average_after"] = os.getloadavg()[0]
    return out


def _efficiency(out: dict, workers: int) -> dict:
    """Dask against one in-process thread: wall (raw, stall-corrected) and CPU basis."""
    one, dk = out.get(RUNS[0]), out.get("dask")
    if one is None or dk is None:
        return {"scaling_efficiency": None,
                "scaling_efficiency_note": "needs both the one-thread and the dask execution"}
    k = dk["workers"] or workers
    return {
        "scaling_efficiency": dk["vehicle_steps_per_s"] / (k * one["vehicle_steps_per_s"]),
        "scaling_efficiency_stall_corrected": dk["vehicle_steps_per_s_stall_corrected"]
        / (k * one["vehicle_steps_per_s_stall_corrected"]),
        # CPU-time basis: 1.0 = the workers spend no more CPU per vehicle-step than one thread
        # in process (Dask's serialisation/scheduling overhead and worker imports lower it)
        "cpu_efficiency": dk["vehicle_steps_per_cpu_s"] / one["vehicle_steps_per_cpu_s"]}
