"""Parts of `cfindi estimate` kept out of cmd_estimate.py (file size): several flights
combined, and static thrust maps from a thrust-stand CSV."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cfindi.cli.estimate_common import FW_ACC_LPF_HZ, FW_GYRO_LPF_HZ, _has_rpm, _span


def flights(args: argparse.Namespace, logs: list, files: list[Path]) -> int:
    """Effectiveness of several flights (files sharing their columns): per flight, combined,
    disagreement flagged; only consistent, identifiable values are written."""
    from cfindi.ident import paramfile
    from cfindi.ident.combine import combine_flights
    from cfindi.ident.effectiveness import estimate_effectiveness
    from cfindi.ident.rpm import estimate_tau_rpm

    per = []
    for lg in logs:
        fw_log = lg.kind in ("usdlog", "cfclient")
        g = args.gyro_lpf if args.gyro_lpf is not None else (FW_GYRO_LPF_HZ if fw_log else None)
        tau, tau_ci = args.tau, None
        if tau is None and _has_rpm(lg):
            r = estimate_tau_rpm(lg, rate_hz=args.rate, t_span=_span(args))
            tau, tau_ci = r.tau, r.tau_ci95
        est = estimate_effectiveness
        if getattr(args, "method", "auto") == "rpm":      # measured rotor speed, per flight
            from cfindi.ident.rpm_effectiveness import estimate_effectiveness_rpm as est
        res = est(lg, tau=tau, tau_ci95=tau_ci, cutoff_hz=args.cutoff, rate_hz=args.rate,
                  t_span=_span(args), gyro_lpf_hz=g or None, bootstrap=args.bootstrap)
        per.append(res.to_dict())
    names = [str(f) for f in files]
    comb = combine_flights(per, names)
    warnings = [f"{n}: {w}" for n, d in zip(names, per) for w in d["warnings"]]
    warnings += comb["warnings"]
    out = {"estimator": "effectiveness", "flights": dict(zip(names, per)),
           "combined": comb["firmware"], "unidentifiable": comb["unidentifiable"],
           "warnings": warnings}
    params = {k: c["value"] for k, c in comb["firmware"].items() if c["uploadable"]}
    if args.params_out:
        p = paramfile.write_params(args.params_out, params,
                                   ci95={k: comb["firmware"][k]["ci95"] for k in params},
                                   source=", ".join(names), estimator="effectiveness",
                                   remove=comb["unidentifiable"])
        out["params_file"] = str(p)
    if args.json:
        sys.stdout.write(json.dumps(out, indent=2, default=float) + "\n")
        return 0
    print(f"cfindi estimate effectiveness: {len(files)} flights")
    for k, c in comb["firmware"].items():
        each = ", ".join(f"{v:.4g}" for v in c["per_flight"].values())
        print(f"  {k} = {c['value']:.6g} ± {c['ci95']:.2g} (combined; flights: {each})"
              + ("" if c["uploadable"] else "  NOT UPLOADABLE"))
    for w in warnings:
        print(f"  WARNING: {w}")
    if args.params_out:
        print(f"  parameters written to {out['params_file']}")
    return 0


def thrust_stand(args: argparse.Namespace) -> int:
    """Static thrust maps (linear, quadratic, voltage) from a thrust-stand CSV."""
    from cfindi.ident.thrust_models import fit_thrust_models, read_thrust_stand, repeat_spread

    data = read_thrust_stand(args.log[0])
    ch = fit_thrust_models(data)
    out = ch.to_dict()
    out["log"] = str(args.log[0])
    out["repeat_spread_rms_rel"] = repeat_spread(data)
    hov = {}
    pmax = float(data.pwm.max())
    for v in args.vbat:   # no extrapolation beyond the measured PWM range
        hov[f"{v:g}"] = {k: (h if h <= pmax else float("nan")) for k, m in ch.models.items()
                         for h in [m.hover_pwm(args.mass, v)]}
    out["hover_pwm"] = {"mass_kg": args.mass, "by_vbat": hov}
    if args.params_out:
        from cfindi.ident import paramfile

        b = ch.best
        tab = {"model": b.name, "coef": [float(c) for c in b.coef],
               "input": "pwm/65535 (and vbat [V] for 'voltage')", "output": "total thrust [N]",
               "criterion": ch.criterion, "cv_rms_rel_error": b.cv_rms_rel,
               "linear_rms_rel_error": ch.models["linear"].rms_rel,
               "source": str(args.log[0])}
        out["params_file"] = str(paramfile.write_params(
            args.params_out, {}, source=str(args.log[0]), estimator="thrust-map (stand)",
            extra_tables={"thrust_map": tab}))
    if args.json:
        sys.stdout.write(json.dumps(out, indent=2, default=float) + "\n")
        return 0
    lo, hi = ch.range_n
    print(f"cfindi estimate thrust-map: {args.log[0]} (thrust stand, {ch.n} rows in "
          f"{lo:.3f}-{hi:.3f} N = 20-80 % of the measured range)")
    for k, m in ch.models.items():
        mark = "  <- chosen" if k == ch.chosen else ""
        print(f"  {k:9s} RMS rel. error {100 * m.rms_rel:5.1f} %  (5-fold CV "
              f"{100 * m.cv_rms_rel:5.1f} %){mark}")
    print(f"  repeated measurements at one PWM spread "
          f"{100 * out['repeat_spread_rms_rel']:.1f} % RMS")
    for v, d in hov.items():
        print(f"  hover PWM for {args.mass * 1e3:.1f} g at {v} V: " +
              ", ".join(f"{k} {p:.0f}" if p == p else f"{k} beyond the measured range"
                        for k, p in d.items()))
    return 0


def flights_tau_k(args: argparse.Namespace, logs: list, files: list[Path]) -> int:
    """τ (``actuator``) or K_cmd (``thrust-map``) of several flights: per flight, combined
    (inverse-variance), disagreement beyond the intervals flagged (Cochran Q at 1 %, as for
    effectiveness); only a consistent value is written."""
    from cfindi.fw.ident_names import ACT_DYN, K_THR_KEY
    from cfindi.ident import paramfile
    from cfindi.ident.combine import combine_flights
    from cfindi.ident.signals import alpha_from_tau

    key = "tau_s" if args.verb == "actuator" else "K_cmd"
    per, per_full = [], []
    for lg in logs:
        d = _one_tau_k(args, lg)
        per_full.append(d)
        v, c = (d["tau_fit_s"], d["tau_fit_ci95_s"]) if key == "tau_s" else \
            (d["K_cmd"], d["K_cmd_ci95"])
        per.append({"firmware": {key: {"value": v, "ci95": c, "uploadable": True}},
                    "warnings": d.get("warnings", [])})
    names = [str(f) for f in files]
    comb = combine_flights(per, names)
    c = comb["firmware"][key]
    warnings = [f"{n}: {w}" for n, d in zip(names, per) for w in d["warnings"]]
    warnings += comb["warnings"]
    out = {"estimator": args.verb, "flights": dict(zip(names, per_full)), "combined": c,
           "unidentifiable": comb["unidentifiable"], "warnings": warnings}
    if args.params_out:
        if key == "tau_s":
            a = alpha_from_tau(c["value"]) if c["uploadable"] else None
            params = {n: a for n in ACT_DYN} if a is not None else {}
            p = paramfile.write_params(args.params_out, params, source=", ".join(names),
                                       estimator="actuator",
                                       remove=[] if params else list(ACT_DYN))
        else:
            extra = {K_THR_KEY: c["value"]} if c["uploadable"] else {}
            p = paramfile.write_params(args.params_out, {}, not_uploadable=extra,
                                       source=", ".join(names), estimator="thrust-map")
        out["params_file"] = str(p)
    if args.json:
        sys.stdout.write(json.dumps(out, indent=2, default=float) + "\n")
        return 0
    unit = "s" if key == "tau_s" else "(m/s²)/unit"
    each = ", ".join(f"{v:.4g}" for v in c["per_flight"].values())
    print(f"cfindi estimate {args.verb}: {len(files)} flights")
    print(f"  {key} = {c['value']:.5g} ± {c['ci95']:.2g} {unit} (combined; flights: {each})"
          + ("" if c["uploadable"] else "  NOT WRITTEN (flights disagree)"))
    for w in warnings:
        print(f"  WARNING: {w}")
    if args.params_out:
        print(f"  parameters written to {out['params_file']}")
    return 0


def _one_tau_k(args: argparse.Namespace, lg) -> dict:
    """The single-flight result dict of ``actuator`` or ``thrust-map`` (default options)."""
    from cfindi.ident.rpm import estimate_tau_rpm

    fw_log = lg.kind in ("usdlog", "cfclient")
    acc = args.acc_lpf if args.acc_lpf is not None else (FW_ACC_LPF_HZ if fw_log else None)
    rpm = _has_rpm(lg) and getattr(args, "method", "auto") != "steps"
    if args.verb == "actuator":
        if rpm:
            return estimate_tau_rpm(lg, rate_hz=args.rate, t_span=_span(args)).to_dict()
        from cfindi.ident.actuator import estimate_actuator

        return estimate_actuator(lg, command=args.command_column, response=args.response,
                                 rate_hz=args.rate, min_step=args.min_step, hold_s=args.hold,
                                 delay_s=args.delay, fit_delay=args.fit_delay,
                                 t_span=_span(args), acc_lpf_hz=acc or None).to_dict()
    from cfindi.ident.thrust_map import estimate_thrust_map

    tau = args.tau
    if tau is None and rpm:
        tau = estimate_tau_rpm(lg, rate_hz=args.rate, t_span=_span(args)).tau
    return estimate_thrust_map(lg, tau=tau, cutoff_hz=args.cutoff, rate_hz=args.rate,
                               t_span=_span(args), acc_lpf_hz=acc or None).to_dict()
