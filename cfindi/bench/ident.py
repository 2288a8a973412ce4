"""`cfindi bench ident`: accuracy of the estimators on simulated identification flights.

For the default cf21 and a modified vehicle (τ = 45 ms, mass 33 g, inertia ×1.15, rotor inertia
×1.5) and ``--ident-seeds`` noise seeds: fly :func:`cfindi.ident.flight.simulate_identification`,
run the three estimators, report the error of each estimate against the plant's truth
(mean and worst, percent) next to the acceptance limits, and the wall time.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

LIMITS = {"tau_fit": 3.0, "tau_63": 10.0, "g1_p": 5.0, "g1_q": 5.0, "g1_r": 5.0, "G2": 20.0,
          "K_cmd": 3.0}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--ident-seeds", type=int, default=3, help="ident: noise seeds per vehicle")


def _vehicles():
    from cfindi.params import load_vehicle

    v = load_vehicle("cf21")
    inertia = tuple(tuple(1.15 * x for x in row) for row in v.inertia)
    return {"cf21": v, "modified": v.with_(motor_tau=0.045, mass=0.033, inertia=inertia,
                                           rotor_inertia=1.5 * v.rotor_inertia)}


def run(args: argparse.Namespace) -> dict:
    from cfindi.fw import ident_names as FN
    from cfindi.ident.actuator import estimate_actuator
    from cfindi.ident.effectiveness import estimate_effectiveness
    from cfindi.ident.flight import simulate_identification, truth_values
    from cfindi.ident.thrust_map import estimate_thrust_map
    from cfindi.logs import read_log

    n = 2 if getattr(args, "quick", False) else int(getattr(args, "ident_seeds", 3))
    out: dict = {"seeds": n, "limits_percent": LIMITS, "vehicles": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for name, v in _vehicles().items():
            tr = truth_values(v)
            errs = {k: [] for k in LIMITS}
            t_sim = t_est = 0.0
            for seed in range(100, 100 + n):
                t0 = time.perf_counter()
                _, p = simulate_identification(v, Path(tmp) / f"{name}{seed}.csv", seed=seed)
                t1 = time.perf_counter()
                log = read_log(p)
                a = estimate_actuator(log)
                e = estimate_effectiveness(log, tau=a.tau_fit)
                k = estimate_thrust_map(log, tau=a.tau_fit)
                t_est += time.perf_counter() - t1
                t_sim += t1 - t0
                errs["tau_fit"].append(a.tau_fit / tr["tau"] - 1)
                errs["tau_63"].append(a.tau_63 / tr["tau"] - 1)
                for i, ax in enumerate("pqr"):
                    errs[f"g1_{ax}"].append(e.axis(ax).g1 / tr[FN.G1[i]] - 1)
                errs["G2"].append(e.axis("r").g2_si / tr["G2_si"] - 1)
                errs["K_cmd"].append(k.k_cmd / tr["K_cmd"] - 1)
            out["vehicles"][name] = {
                "truth": tr,
                "mean_error_percent": {k: 100 * float(np.mean(v_)) for k, v_ in errs.items()},
                "worst_abs_error_percent": {k: 100 * float(np.max(np.abs(v_)))
                                            for k, v_ in errs.items()},
                "within_limits": all(100 * np.max(np.abs(errs[k])) <= LIMITS[k] for k in LIMITS),
                "wall_s_per_flight": {"simulate": t_sim / n, "estimate": t_est / n}}
    out["real_shaped_60s"] = real_shaped_timing()
    return out


#: wall-time budget per estimator on a 60 s 500 Hz real-shaped log [s]
BUDGET_S = 2.0


def real_shaped_timing(duration: float = 60.0, seed: int = 0, probe_s: float = 10.0) -> dict:
    """Wall time of each default estimator on a 60 s, 500 Hz real-shaped log (PWM only, drops,
    RPM deck; cfindi.ident.synthlog), raw and with hypervisor-paused intervals left out
    (cfindi.bench.stalls), and the process CPU time (what the other engineers' load does not
    inflate: on the shared 2-core VM the run queue, not the hypervisor, stretches wall time)."""
    from cfindi.bench import stalls
    from cfindi.ident.actuator import estimate_actuator  # noqa: F401  (import cost not timed)
    from cfindi.ident.effectiveness import estimate_effectiveness
    from cfindi.ident.pwm_map import estimate_pwm_maps
    from cfindi.ident.rpm import estimate_tau_rpm
    from cfindi.ident.rpm_effectiveness import estimate_effectiveness_rpm
    from cfindi.ident.synthlog import SENSOR_LPF_HZ, real_shaped_log
    from cfindi.ident.thrust_map import estimate_thrust_map

    log, _ = real_shaped_log(seed, duration=duration)
    r0 = estimate_tau_rpm(log)                       # warm-up (numba kernels, caches)
    estimate_effectiveness(log, tau=r0.tau, tau_ci95=r0.tau_ci95, bootstrap=20)
    estimate_effectiveness_rpm(log, tau=r0.tau, tau_ci95=r0.tau_ci95, bootstrap=20)
    probes = stalls.start_probe(probe_s)   # covers the jobs below (≈ 2-6 s on the loaded VM)
    res = {}
    jobs = {"actuator (PWM -> RPM)": lambda: estimate_tau_rpm(log),
            "effectiveness (200 bootstrap, tau redrawn)":
                lambda: estimate_effectiveness(log, tau=r0.tau, tau_ci95=r0.tau_ci95),
            "effectiveness --method rpm (IV, 200 bootstrap, tau redrawn)":
                lambda: estimate_effectiveness_rpm(log, tau=r0.tau, tau_ci95=r0.tau_ci95,
                                                   gyro_lpf_hz=SENSOR_LPF_HZ[0]),
            "effectiveness --method rpm, tau searched (no tau given)":
                lambda: estimate_effectiveness_rpm(log, gyro_lpf_hz=SENSOR_LPF_HZ[0]),
            "thrust-map": lambda: estimate_thrust_map(log, tau=r0.tau),
            "thrust-map PWM-level maps": lambda: estimate_pwm_maps(log, tau=r0.tau,
                                                                   acc_lpf_hz=30.0)}
    spans, cpu = {}, {}
    for name, fn in jobs.items():
        t0, c0 = time.monotonic(), time.process_time()
        fn()
        spans[name] = (t0, time.monotonic())
        cpu[name] = time.process_time() - c0
    rep = stalls.read_report(probes, timeout=probe_s + 20.0)
    for name, (a, b) in spans.items():
        paused = stalls.overlap_time(a, b, rep.stalls)
        res[name] = {"wall_s": b - a, "wall_s_without_pauses": b - a - paused,
                     "cpu_s": cpu[name],
                     "within_budget": (b - a - paused) <= BUDGET_S}
    return {"duration_s": duration, "rate_hz": 500.0, "rows": len(log), "budget_s": BUDGET_S,
            "estimators": res, "stalls": rep.summary()}
