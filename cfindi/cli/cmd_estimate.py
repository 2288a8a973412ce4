"""`cfindi estimate effectiveness|actuator|thrust-map LOG`: identification from a flight log.

Prints a summary (or JSON with ``--json``), writes PNG fit plots to ``--out DIR`` (default
``<log dir>/<log stem>-<verb>/``; ``--no-plots`` to skip) and, with ``--params-out FILE``,
merges the results into a parameter TOML the link layer can upload (cfindi.ident.paramfile).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cfindi.logs import read_log


def _span(args: argparse.Namespace) -> tuple[float, float] | None:
    if args.t0 is None and args.t1 is None:
        return None
    return (float("-inf") if args.t0 is None else args.t0,
            float("inf") if args.t1 is None else args.t1)


def _simulate(args: argparse.Namespace) -> int:
    from cfindi.ident.flight import simulate_identification, truth_values
    from cfindi.params import load_vehicle

    v = load_vehicle(args.vehicle)
    if args.tau is not None:
        v = v.with_(motor_tau=args.tau)
    from cfindi.ident.paramfile import read_params

    prm = read_params(args.params) if args.params else None
    res, path = simulate_identification(v, args.log, seed=args.seed, controller=args.controller,
                                        params=prm)
    out = {"log": str(path), "status": res.overall_status.name, "truth": truth_values(v)}
    if args.json:
        sys.stdout.write(json.dumps(out, indent=2, default=float) + "\n")
    else:
        print(f"cfindi estimate simulate: identification flight of {v.name} "
              f"({res.t[-1]:.1f} s, {res.overall_status.name}) written to {path}")
        for k, val in out["truth"].items():
            print(f"  truth {k} = {val:.6g}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from cfindi.ident import paramfile

    if args.verb == "simulate":
        return _simulate(args)
    log = read_log(args.log)
    verb = args.verb
    tau_note = ""
    if args.tau is None and verb != "actuator" and args.params_out and \
            Path(args.params_out).exists():
        from cfindi.ident.signals import tau_from_alpha

        from cfindi.fw.ident_names import ACT_DYN

        alpha = paramfile.load(args.params_out).get("params", {}).get(ACT_DYN[0])
        if alpha is not None:   # an earlier `estimate actuator` into the same file
            args.tau = tau_from_alpha(float(alpha))
            tau_note = (f"actuator model T = {args.tau * 1e3:.2f} ms from {ACT_DYN[0]} "
                        f"in {args.params_out}")
    out_dir = Path(args.out) if args.out else Path(args.log).with_name(
        f"{Path(args.log).stem}-{verb}")
    if verb == "effectiveness":
        from cfindi.ident.effectiveness import estimate_effectiveness
        from cfindi.ident.plots import plot_effectiveness

        res = estimate_effectiveness(log, tau=args.tau, cutoff_hz=args.cutoff,
                                     rate_hz=args.rate, t_span=_span(args),
                                     allow_gaps=args.allow_gaps, gyro_lpf_hz=args.gyro_lpf)
        summary = res.to_dict()
        params = res.fw_params()
        ci = {k: v["ci95"] for k, v in summary["firmware"].items()}
        extra: dict[str, float] = {}
        plot = plot_effectiveness
        lines = [f"{k} = {v:.6g} ± {ci[k]:.2g} (95 %)" for k, v in params.items()]
        lines += [f"R² {ax}: {d['r2']:.3f}" for ax, d in summary["si"].items()]
    elif verb == "actuator":
        from cfindi.ident.actuator import estimate_actuator
        from cfindi.ident.plots import plot_actuator

        res = estimate_actuator(log, command=args.command_column, response=args.response,
                                rate_hz=args.rate, min_step=args.min_step, hold_s=args.hold,
                                delay_s=args.delay, fit_delay=args.fit_delay, t_span=_span(args),
                                allow_gaps=args.allow_gaps, acc_lpf_hz=args.acc_lpf)
        summary = res.to_dict()
        params = res.fw_params()
        ci = {k: res.act_dyn_ci95 for k in params}
        extra = {}
        plot = plot_actuator
        lines = [f"T (eq 3.11 fit)  = {res.tau_fit * 1e3:.2f} ± {res.tau_fit_ci95 * 1e3:.2f} ms "
                 f"over {len(res.steps)} steps",
                 f"T (63.2 % rule) = {res.tau_63 * 1e3:.2f} ± {res.tau_63_ci95 * 1e3:.2f} ms",
                 f"{'/'.join(res.fw_params())} = {res.act_dyn:.5f} (α at 500 Hz)"]
    else:
        from cfindi.ident.plots import plot_thrust_map
        from cfindi.ident.thrust_map import K_THR_FIRMWARE, estimate_thrust_map

        res = estimate_thrust_map(log, tau=args.tau, cutoff_hz=args.cutoff, rate_hz=args.rate,
                                  t_span=_span(args), allow_gaps=args.allow_gaps,
                                  acc_lpf_hz=args.acc_lpf)
        summary = res.to_dict()
        params = {}
        ci = {}
        from cfindi.fw.ident_names import K_THR_KEY

        extra = {K_THR_KEY: res.k_cmd}
        plot = plot_thrust_map
        lines = [f"K_cmd = {res.k_cmd:.5g} ± {res.k_cmd_ci95:.2g} (m/s²)/unit (95 %), "
                 f"R² {res.r2:.3f}",
                 f"firmware K_thr = {K_THR_FIRMWARE:.4g}: ratio {res.k_cmd / K_THR_FIRMWARE:.4f}",
                 f"hover command = {res.hover_command:.0f}"]
    figures = [] if args.no_plots else [str(p) for p in plot(res, out_dir)]
    summary["figures"] = figures
    summary["log"] = str(args.log)
    if tau_note:
        summary["tau_note"] = tau_note
    if args.params_out:
        p = paramfile.write_params(args.params_out, params, ci95=ci, not_uploadable=extra,
                                   source=str(args.log), estimator=verb)
        summary["params_file"] = str(p)
    if args.json:
        sys.stdout.write(json.dumps(summary, indent=2, default=float) + "\n")
    else:
        print(f"cfindi estimate {verb}: {args.log}")
        if tau_note:
            print("  " + tau_note)
        for ln in lines:
            print("  " + ln)
        for f in figures:
            print(f"  figure: {f}")
        if args.params_out:
            print(f"  parameters written to {summary['params_file']}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `estimate` sub-command."""
    p = sub.add_parser("estimate", help="estimate INDI parameters from a flight log",
                       description=__doc__.splitlines()[0])
    p.add_argument("verb", choices=["effectiveness", "actuator", "thrust-map", "simulate"],
                   help="an estimator, or 'simulate': fly the identification manoeuvre in the "
                        "simulator and write LOG")
    p.add_argument("log", help="flight log: cfindi CSV (+ .json sidecar), cfclient CSV or usdlog "
                               "(for 'simulate': the log to write)")
    p.add_argument("--vehicle", default="cf21", help="simulate: vehicle (cf21)")
    p.add_argument("--seed", type=int, default=0, help="simulate: sensor-noise seed")
    p.add_argument("--controller", choices=["indi", "pid"], default="indi",
                   help="simulate: onboard controller flying the manoeuvre")
    p.add_argument("--params", help="simulate: parameter TOML set on the onboard controller "
                   "before take-off (e.g. the identified one, to verify it)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", help="directory for the PNG figures")
    p.add_argument("--no-plots", action="store_true", help="do not write figures")
    p.add_argument("--params-out", help="merge the results into this parameter TOML")
    p.add_argument("--tau", type=float, help="actuator time constant [s] for the model A' "
                   "(default: ctrlINDI.act_dyn_p of an existing --params-out file, else the "
                   "log's ctrlINDI.act_dyn_*); simulate: the plant's motor_tau")
    p.add_argument("--cutoff", type=float, default=8.0, help="filter H cutoff [Hz] (8)")
    p.add_argument("--rate", type=float, help="resampling rate [Hz] (default: the log's)")
    p.add_argument("--allow-gaps", action="store_true", help="mask holes in the log (radio "
                   "packet loss) with 0.5 s margins instead of refusing the log")
    p.add_argument("--gyro-lpf", type=float, help="gyro low-pass of the logged rates [Hz] "
                   "(real Crazyflie: 80); the commands get the same filter")
    p.add_argument("--acc-lpf", type=float, help="accelerometer low-pass [Hz] (real Crazyflie: "
                   "30); modelled in the step fit and applied to the thrust command")
    p.add_argument("--t0", type=float, help="analyse from this time [s]")
    p.add_argument("--t1", type=float, help="analyse up to this time [s]")
    p.add_argument("--command", dest="command_column",  # not args.command: the sub-command name
                   help="actuator: step command column (default: thrust command)")
    from cfindi.fw.ident_names import ACC_BODY

    p.add_argument("--response", default=ACC_BODY[2],
                   help=f"actuator: response column ({ACC_BODY[2]})")
    p.add_argument("--min-step", type=float, default=1000.0,
                   help="actuator: smallest command step to use (1000 units)")
    p.add_argument("--hold", type=float, default=0.38, help="actuator: hold after a step [s]")
    p.add_argument("--delay", type=float, default=0.0, help="actuator: known sensor delay [s]")
    p.add_argument("--fit-delay", action="store_true", help="actuator: fit a dead time too")
    p.set_defaults(func=_run)
