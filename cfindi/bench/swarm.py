"""`cfindi bench swarm`: how many vehicles one host flies offboard at 100 Hz, threads vs processes.

For each N: N real-time mocks in child processes of ``--swarm-mocks-per-process`` vehicles each
(one shared-memory world, every log packet's send time recorded) and the ground station either
as threads of this interpreter (the :class:`~cfindi.swarm.SwarmRunner`: one mission runner per
vehicle, each loop step on its vehicle's cflib receive thread) or as one process per vehicle (a
:class:`~cfindi.mission.runner.MissionRunner` each). Every vehicle flies an offboard hover; per
vehicle the loop rate, host-added jitter p99 and sample -> setpoint latency p99
(:mod:`cfindi.bench.offboard_timing`) raw and with the machine stalls of per-CPU sleep probes
left out (:mod:`cfindi.bench.stalls`), and the ground station's CPU per vehicle. A vehicle passes
at >= 95 Hz, host-added jitter p99 < 2 ms and latency p99 < 1 ms; N passes when every vehicle
does ("raw" and "excluding machine stalls" verdicts are both given).
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import subprocess
import sys
import threading
import time

import numpy as np

TARGETS = {"rate_hz": 95.0, "host_added_jitter_p99_ms": 2.0, "latency_p99_ms": 1.0}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--swarm-n", default="1,2,4,8", help="vehicle counts to try (comma list)")
    p.add_argument("--swarm-modes", default="threads,processes",
                   help="ground-station layouts: threads (one interpreter), processes (one per "
                        "vehicle)")
    p.add_argument("--swarm-hover", type=float, default=5.0, help="hover time per run [s]")
    p.add_argument("--swarm-mocks-per-process", type=int, default=4,
                   help="mock vehicles per mock process (one shared-memory world for all)")
    p.add_argument("--swarm-budget-s", type=float, default=0.0,
                   help="wall-time budget of the whole bench [s]: a run that would not fit is "
                        "skipped and reported as such (default 900, --quick 240)")


def run_estimate_s(n: int, hover_s: float) -> float:
    """Rough wall time of one run [s]: mock start, connect + preflight, take-off, hover,
    landing and the per-vehicle start-up (an upper planning figure on a loaded 2-core host)."""
    return 20.0 + hover_s + 6.5 + 2.5 * n


def largest_passing(runs: list[dict], mode: str, key: str) -> int:
    """Largest N of ``mode`` that passed ``key`` with every smaller tested N passing too
    (0: the smallest failed or nothing ran; a skipped or failed size ends the sequence)."""
    best = 0
    for r in sorted((r for r in runs if r["mode"] == mode), key=lambda r: r["n"]):
        if not r.get(key):
            break
        best = r["n"]
    return best


def summary(runs: list[dict]) -> dict:
    """Per layout, per N: the worst vehicle's figures (raw / excluding machine stalls) and the
    CPU per vehicle — how they grow with N."""
    keys = ("min_rate_hz", "worst_host_added_jitter_p99_ms",
            "worst_host_added_jitter_p99_ms_excluding_machine_stalls", "worst_latency_p99_ms",
            "worst_latency_p99_ms_excluding_machine_stalls", "ground_cpu_per_vehicle_pct",
            "mock_cpu_per_vehicle_pct", "pass_raw", "pass_excluding_machine_stalls")
    out: dict = {}
    for r in runs:
        row = {k: r.get(k) for k in keys} if "error" not in r and "skipped" not in r else {
            "error": r.get("error") or r.get("skipped")}
        out.setdefault(r["mode"], {})[str(r["n"])] = row
    return out


def grid_ned(n: int, spacing: float = 0.6) -> list[tuple[float, float, float]]:
    """Start positions NED [m] of n vehicles on a square grid centred on the origin."""
    cols = int(np.ceil(np.sqrt(n)))
    off = spacing * (cols - 1) / 2
    return [(spacing * (i % cols) - off, spacing * (i // cols) - off, 0.0) for i in range(n)]


class _Mocks:
    """The N mocks in ``groups`` child processes sharing one world (shared memory)."""

    def __init__(self, n: int, groups: int) -> None:
        from cfindi.mock import World

        groups = max(1, min(groups, n))
        self.world = World(n, shm_name=f"cfindi_bench_{os.getpid()}_{n}") if groups > 1 else None
        shm = "-" if self.world is None else self.world._shm.name
        sizes = [n // groups + (1 if g < n % groups else 0) for g in range(groups)]
        firsts = [sum(sizes[:g]) for g in range(groups)]
        self.ps = [subprocess.Popen([sys.executable, "-m", "cfindi.bench.swarm_procs", "mocks",
                                     str(n), str(f), str(c), shm], stdin=subprocess.PIPE,
                                    stdout=subprocess.PIPE, text=True)
                   for f, c in zip(firsts, sizes)]
        heads = [json.loads(p.stdout.readline()) for p in self.ps]
        self.uris = [u for h in heads for u in h["uris"]]

    def dump(self) -> dict:
        for p in self.ps:
            p.stdin.write("dump\n")
            p.stdin.flush()
        outs = [json.loads(p.stdout.readline()) for p in self.ps]
        for p in self.ps:
            p.wait(30)
        seps = [o["min_separation_m"] for o in outs if o.get("min_separation_m") is not None]
        return {"sends": [s for o in outs for s in o["sends"]],
                "cpu_s": sum(o["cpu_s"] for o in outs), "min_separation_m": min(seps, default=None)}

    def close(self) -> None:
        for p in self.ps:
            if p.poll() is None:
                p.kill()
        if self.world is not None:
            self.world.close()


def _fly_threads(uris: list[str], hover_s: float, go) -> tuple[list[dict], float]:
    from cfindi.swarm import SwarmRunner, swarm_from_dict

    n = len(uris)
    vehicles = [{"name": f"cf{i + 1}", "uri": u, "start_ned": list(p)}
                for i, (u, p) in enumerate(zip(uris, grid_ned(n)))]
    steps = [{"type": "arm"}, {"type": "takeoff", "height": 0.5, "duration": 1.5, "hold": 1.0},
             {"type": "hover", "duration": hover_s}, {"type": "land", "duration": 1.5}]
    sm = swarm_from_dict({"mission": {"name": "bench_swarm", "mode": "offboard",
                                      "gains": "firmware_like", "min_separation": 0.2,
                                      "safety": {"stale_s": 0.45}},
                          "vehicles": vehicles, "steps": steps}, source="bench")
    runner = SwarmRunner(sm, connect_timeout=60.0)
    started = threading.Event()
    c0 = [0.0]

    def on(name, p) -> None:  # CPU from the first take-off on (connect/preflight excluded)
        if not started.is_set() and not isinstance(p, str) and p.kind == "start":
            t = os.times()
            c0[0] = t.user + t.system
            started.set()
            go()

    runner.progress.connect(on)
    rep = runner.run()
    t = os.times()
    cpu = t.user + t.system - c0[0]
    out = []
    for m in runner.members:
        r = m.report
        out.append({"timing": m.flight.ctrl.timing().tolist() if m.flight else [],
                    "loop": r.loop, "status": r.status, "reason": r.reason,
                    "duration_s": r.duration_s})
    if rep.status == "refused":
        raise RuntimeError(f"swarm refused: {rep.reason}")
    return out, cpu


def _fly_processes(uris: list[str], hover_s: float, go) -> tuple[list[dict], float]:
    ps = [subprocess.Popen([sys.executable, "-m", "cfindi.bench.swarm_procs", "fly", u,
                            str(hover_s)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                           text=True) for u in uris]
    for p in ps:
        json.loads(p.stdout.readline())  # ready
    go()
    for p in ps:
        p.stdin.write("go\n")
        p.stdin.flush()
    out = [json.loads(p.stdout.readline()) for p in ps]
    for p in ps:
        p.wait(30)
    return out, float(sum(o["cpu_s"] for o in out))


def _vehicle(res: dict, sends: list, stalls: list) -> dict:
    from cfindi.bench.offboard_timing import breakdown, match_sends

    tm = np.asarray(res["timing"], dtype=float).reshape(-1, 4)
    tb = breakdown(tm, match_sends(tm[:, 0], np.asarray(sends, float).reshape(-1, 3)), stalls)
    rate = (res.get("loop") or {}).get("rate_hz")
    v = {"status": res["status"], "reason": res.get("reason", ""), "rate_hz": rate,
         "host_added_jitter_p99_ms": tb.get("host_added_jitter_p99_ms"),
         "host_added_jitter_p99_ms_excluding_machine_stalls":
             tb.get("host_added_jitter_p99_ms_excluding_machine_stalls"),
         "latency_p99_ms": tb.get("latency_p99_ms"),
         "latency_p99_ms_excluding_machine_stalls":
             tb.get("latency_p99_ms_excluding_machine_stalls"),
         "loop_jitter_p99_ms": tb.get("loop_jitter_p99_ms"), "steps": tb.get("steps")}

    def ok(sfx: str) -> bool:
        vals = (rate, v["host_added_jitter_p99_ms" + sfx], v["latency_p99_ms" + sfx])
        return (res["status"] == "completed" and None not in vals
                and vals[0] >= TARGETS["rate_hz"]
                and vals[1] < TARGETS["host_added_jitter_p99_ms"]
                and vals[2] < TARGETS["latency_p99_ms"])

    v["pass_raw"], v["pass_excluding_machine_stalls"] = ok(""), ok("_excluding_machine_stalls")
    return v


def _worst(vs: list[dict], key: str) -> float | None:
    vals = [v[key] for v in vs if v.get(key) is not None]
    return max(vals) if vals else None


def run_one(n: int, mode: str, hover_s: float, per_mock_process: int = 4) -> dict:
    from cfindi.bench.stalls import read_report, start_probe

    mocks = _Mocks(n, -(-n // per_mock_process))
    probes: list = []

    def go() -> None:  # one sleep probe per CPU for about the flight (waited for below)
        probes.extend(start_probe(hover_s + 6.5 + 0.5 * n))

    try:
        t0 = time.monotonic()
        fly = _fly_threads if mode == "threads" else _fly_processes
        res, cpu = fly(mocks.uris, hover_s, go)
        wall = time.monotonic() - t0
        d = mocks.dump()
    finally:
        mocks.close()
    machine = read_report(probes, timeout=60.0)
    vs = [_vehicle(r, s, machine.stalls) for r, s in zip(res, d["sends"])]
    fly_s = float(np.median([r["duration_s"] for r in res]))
    return {
        "n": n, "mode": mode, "mock_processes": len(mocks.ps), "wall_s": round(wall, 2),
        "flight_s": round(fly_s, 2),
        "pass_raw": all(v["pass_raw"] for v in vs),
        "pass_excluding_machine_stalls": all(v["pass_excluding_machine_stalls"] for v in vs),
        "min_rate_hz": min((v["rate_hz"] or 0.0) for v in vs),
        "worst_host_added_jitter_p99_ms": _worst(vs, "host_added_jitter_p99_ms"),
        "worst_host_added_jitter_p99_ms_excluding_machine_stalls":
            _worst(vs, "host_added_jitter_p99_ms_excluding_machine_stalls"),
        "worst_latency_p99_ms": _worst(vs, "latency_p99_ms"),
        "worst_latency_p99_ms_excluding_machine_stalls":
            _worst(vs, "latency_p99_ms_excluding_machine_stalls"),
        "ground_cpu_per_vehicle_pct": round(100.0 * cpu / (n * fly_s), 1),
        "mock_cpu_per_vehicle_pct": round(100.0 * d["cpu_s"] / (n * wall), 1),
        "true_min_separation_m": d.get("min_separation_m"),
        "machine_stalls": machine.summary(), "vehicles": vs,
    }


def run(args: argparse.Namespace) -> dict:
    logging.getLogger("cflib").setLevel(logging.CRITICAL)
    ns = [int(x) for x in str(getattr(args, "swarm_n", "1,2,4,8")).split(",") if x.strip()]
    modes = [m.strip() for m in str(getattr(args, "swarm_modes", "threads,processes")).split(",")]
    hover = 3.0 if getattr(args, "quick", False) else float(getattr(args, "swarm_hover", 5.0))
    per = max(1, int(getattr(args, "swarm_mocks_per_process", 4)))
    budget = float(getattr(args, "swarm_budget_s", 0.0) or 0.0) or (
        240.0 if getattr(args, "quick", False) else 900.0)
    load0 = os.getloadavg()
    runs = []
    t_start = time.monotonic()
    for n in ns:
        for mode in modes:
            left = budget - (time.monotonic() - t_start)
            if run_estimate_s(n, hover) > left:  # bounded: the calm-machine run stays short
                runs.append({"n": n, "mode": mode, "skipped": f"time budget: ~"
                             f"{run_estimate_s(n, hover):.0f} s needed, {left:.0f} s left of "
                             f"{budget:g} s (--swarm-budget-s)"})
                continue
            try:
                runs.append(run_one(n, mode, hover, per))
            except Exception as exc:  # noqa: BLE001 - one failed size keeps the others
                runs.append({"n": n, "mode": mode, "error": f"{type(exc).__name__}: {exc}"})
            print(json.dumps({k: runs[-1].get(k) for k in (
                "n", "mode", "pass_raw", "pass_excluding_machine_stalls", "min_rate_hz",
                "worst_host_added_jitter_p99_ms", "worst_latency_p99_ms",
                "worst_latency_p99_ms_excluding_machine_stalls",
                "ground_cpu_per_vehicle_pct", "error")}), file=sys.stderr, flush=True)
    largest = {mode: {key: largest_passing(runs, mode, key)
                      for key in ("pass_raw", "pass_excluding_machine_stalls")}
               for mode in modes}
    return {"targets": {**TARGETS, "n": ">= 8"}, "hover_s": hover, "largest_n": largest,
            "summary": summary(runs), "budget_s": budget,
            "wall_s": round(time.monotonic() - t_start, 1),
            "load_average_before": [round(x, 2) for x in load0],
            "load_average_after": [round(x, 2) for x in os.getloadavg()],
            "cpus": os.cpu_count(), "runs": runs,
            "note": "N mocks in ceil(N / mocks-per-process) child processes (one shared-memory "
                    "world) on the same 2-core machine as the ground station; CPU per vehicle "
                    "= ground-station CPU time during the flights / (N x flight time); the "
                    "machine was shared with other work (load averages given)"}
