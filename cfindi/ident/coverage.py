"""Coverage study: do the 95 % intervals contain the truth at their nominal rate?

Over ``n`` seeded real-shaped synthetic logs (cfindi.ident.synthlog: 500 Hz, PWM only, dropped
records, battery sag, RPM deck, coloured disturbance) the whole default pipeline runs — τ from
PWM → RPM, then G1/G2 (80 Hz gyro filter modelled, as the CLI does for firmware logs) with τ's
uncertainty redrawn in the block bootstrap — and the fraction of intervals containing the true
value is counted per parameter. ``method="rpm"``: the same with G1/G2 from measured rotor speed
(cfindi.ident.rpm_effectiveness: IV fit, block bootstrap of the IV fit, τ redrawn).
``python -m cfindi.ident.coverage [N] [rpm]`` runs it and prints the table
(docs/identification.md).
"""
from __future__ import annotations

import sys
import time

import numpy as np

from cfindi.errors import ConfigError
from cfindi.fw import ident_names as FN


def coverage_study(n: int = 50, *, seed0: int = 1000, duration: float = 30.0,
                   bootstrap: int = 200, method: str = "default",
                   block_s: float = 1.0) -> dict:
    """Run the study (``method`` "default" = PWM path, "rpm" = measured rotor speed); returns
    per-parameter hit counts, fractions, median |error|/half-width."""
    from cfindi.ident.effectiveness import estimate_effectiveness
    from cfindi.ident.rpm import estimate_tau_rpm
    from cfindi.ident.rpm_effectiveness import estimate_effectiveness_rpm
    from cfindi.ident.synthlog import SENSOR_LPF_HZ, real_shaped_log

    if method not in ("default", "rpm"):
        raise ConfigError(f"coverage study: unknown method {method!r} (default or rpm)")
    keys = ("tau",) + FN.G1 + ("G2_si",)
    hits = {k: 0 for k in keys}
    ratio: dict[str, list[float]] = {k: [] for k in keys}
    errs: dict[str, list[float]] = {k: [] for k in keys}
    t0 = time.perf_counter()
    for i in range(n):
        log, tr = real_shaped_log(seed0 + i, duration=duration)
        r = estimate_tau_rpm(log)
        est_fn = estimate_effectiveness_rpm if method == "rpm" else estimate_effectiveness
        e = est_fn(log, tau=r.tau, tau_ci95=r.tau_ci95, bootstrap=bootstrap, seed=i,
                   gyro_lpf_hz=SENSOR_LPF_HZ[0], block_s=block_s)
        est = {"tau": (r.tau, r.tau_ci95), "G2_si": (e.axis("r").g2_si, e.axis("r").g2_si_ci95)}
        for j, a in enumerate(e.axes):
            est[FN.G1[j]] = (a.g1, a.g1_ci95)
        for k in keys:
            v, ci = est[k]
            hits[k] += int(abs(v - tr[k]) <= ci)
            errs[k].append(v / tr[k] - 1.0)
            ratio[k].append(abs(v - tr[k]) / ci)
    return {"n_logs": n, "duration_s": duration, "bootstrap": bootstrap, "method": method,
            "block_s": block_s,
            "hits": hits, "coverage": {k: hits[k] / n for k in keys},
            "median_err_over_halfwidth": {k: float(np.median(v)) for k, v in ratio.items()},
            "mean_error": {k: float(np.mean(v)) for k, v in errs.items()},
            "max_abs_error": {k: float(np.max(np.abs(v))) for k, v in errs.items()},
            "wall_s": time.perf_counter() - t0}


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    n = int(args[0]) if args else 50
    res = coverage_study(n, method=args[1] if len(args) > 1 else "default")
    print(f"coverage study ({res['method']} method): {res['n_logs']} logs of "
          f"{res['duration_s']:g} s, "
          f"{res['bootstrap']} bootstrap replicates, {res['wall_s']:.0f} s wall")
    for k, c in res["coverage"].items():
        print(f"  {k:16s} {res['hits'][k]:3d}/{res['n_logs']} = {100 * c:5.1f} %   "
              f"median |error|/half-width {res['median_err_over_halfwidth'][k]:.2f}   "
              f"mean error {100 * res['mean_error'][k]:+.1f} %, "
              f"worst {100 * res['max_abs_error'][k]:.1f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
