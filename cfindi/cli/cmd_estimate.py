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

from cfindi.cli.estimate_common import FW_ACC_LPF_HZ, FW_GYRO_LPF_HZ, _has_rpm, _span
from cfindi.logs import read_logs

def _simulate(args: argparse.Namespace) -> int:
    from cfindi.ident.flight import simulate_identification, truth_values
    from cfindi.params import load_vehicle

    v = load_vehicle(args.vehicle)
    if args.tau is not None:
        v = v.with_(motor_tau=args.tau)
    from cfindi.ident.paramfile import read_params

    prm = read_params(args.params) if args.params else None
    if len(args.log) != 1:
        from cfindi.errors import ConfigError

        raise ConfigError("simulate writes one log: give exactly one LOG path")
    args.log = args.log[0]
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
    verb = args.verb
    if verb == "thrust-map" and len(args.log) == 1:
        from cfindi.ident.thrust_models import looks_like_thrust_stand

        if looks_like_thrust_stand(args.log[0]):
            from cfindi.cli.estimate_more import thrust_stand

            return thrust_stand(args)
    if verb in ("effectiveness", "actuator", "thrust-map"):
        from cfindi.logs import expand_paths

        files = expand_paths(args.log)
        if len(files) > 1:
            logs = [read_logs([f], event=args.event, allow_truncated=args.allow_truncated)
                    for f in files]
            if all(set(lg.names) & set(logs[0].names) for lg in logs[1:]):
                from cfindi.cli.estimate_more import flights, flights_tau_k

                # several flights, not blocks of one
                return (flights if verb == "effectiveness" else flights_tau_k)(args, logs, files)
    log = read_logs(args.log, event=args.event, allow_truncated=args.allow_truncated)
    logs_given = list(args.log)
    args.log = str(log.path)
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
    filt_note = ""
    if log.kind in ("usdlog", "cfclient"):   # firmware-written: gyro.*/acc.* passed the lpf2p
        if args.gyro_lpf is None:
            args.gyro_lpf = FW_GYRO_LPF_HZ
        if args.acc_lpf is None:
            args.acc_lpf = FW_ACC_LPF_HZ
        filt_note = (f"firmware sensor low-passes modelled: gyro {args.gyro_lpf:g} Hz, acc "
                     f"{args.acc_lpf:g} Hz (--gyro-lpf 0 / --acc-lpf 0 to disable)")
    args.gyro_lpf = args.gyro_lpf or None
    args.acc_lpf = args.acc_lpf or None
    tau_ci = None
    if args.tau is None and verb != "actuator" and _has_rpm(log):
        from cfindi.ident.rpm import estimate_tau_rpm

        # τ from the RPM deck; effectiveness carries its uncertainty into G1/G2
        r = estimate_tau_rpm(log, rate_hz=args.rate, t_span=_span(args))
        args.tau, tau_ci = r.tau, r.tau_ci95
        tau_note = (f"actuator model T = {r.tau * 1e3:.2f} ± {r.tau_ci95 * 1e3:.2f} ms from "
                    f"PWM -> RPM (RPM deck)" + (", redrawn in the bootstrap"
                                                if verb == "effectiveness" else ""))
    out_dir = Path(args.out) if args.out else Path(args.log).with_name(
        f"{Path(args.log).stem}-{verb}")
    if verb == "effectiveness":
        from cfindi.ident.effectiveness import estimate_effectiveness
        from cfindi.ident.plots import plot_effectiveness

        if args.method == "rpm":     # measured rotor speed (RPM deck), IV fit
            from cfindi.ident.rpm_effectiveness import estimate_effectiveness_rpm

            res = estimate_effectiveness_rpm(log, tau=args.tau, tau_ci95=tau_ci,
                                             cutoff_hz=args.cutoff, rate_hz=args.rate,
                                             t_span=_span(args), gyro_lpf_hz=args.gyro_lpf,
                                             bootstrap=args.bootstrap)
        else:
            res = estimate_effectiveness(log, tau=args.tau, tau_ci95=tau_ci,
                                         cutoff_hz=args.cutoff, rate_hz=args.rate,
                                         t_span=_span(args), gyro_lpf_hz=args.gyro_lpf,
                                         bootstrap=args.bootstrap)
        summary = res.to_dict()
        params = res.fw_params()
        ci = {k: v["ci95"] for k, v in summary["firmware"].items()}
        extra: dict[str, float] = {}
        plot = plot_effectiveness
        lines = [f"{k} = {d['value']:.6g} ± {d['ci95']:.2g} (95 %, {res.ci_method})"
                 + ("" if d["uploadable"] else "  UNIDENTIFIABLE: not written")
                 for k, d in summary["firmware"].items()]
        lines += [f"R² {ax}: {d['r2']:.3f}" for ax, d in summary["si"].items()]
    elif verb == "actuator" and args.method == "rpm" or (
            verb == "actuator" and args.method == "auto" and _has_rpm(log)):
        from cfindi.ident.rpm import estimate_tau_rpm

        res = estimate_tau_rpm(log, rate_hz=args.rate, t_span=_span(args))
        summary = res.to_dict()
        params = res.fw_params()
        ci = {k: res.tau_ci95 * (1 - res.act_dyn) / (500.0 * res.tau ** 2) for k in params}
        extra = {}
        plot = None
        lines = [f"T (PWM -> RPM) = {res.tau * 1e3:.2f} ± {res.tau_ci95 * 1e3:.2f} ms "
                 f"over {len(res.per_motor)} motors",
                 f"{'/'.join(params)} = {res.act_dyn:.5f} (α at 500 Hz)"]
        lines += [f"faulty channel {k}: {v}" for k, v in res.faulty.items()]
    elif verb == "actuator":
        from cfindi.ident.actuator import estimate_actuator
        from cfindi.ident.plots import plot_actuator

        res = estimate_actuator(log, command=args.command_column, response=args.response,
                                rate_hz=args.rate, min_step=args.min_step, hold_s=args.hold,
                                delay_s=args.delay, fit_delay=args.fit_delay, t_span=_span(args),
                                acc_lpf_hz=args.acc_lpf)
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
                                  t_span=_span(args), acc_lpf_hz=args.acc_lpf)
        summary = res.to_dict()
        params = {}
        ci = {}
        from cfindi.fw.ident_names import K_THR_KEY

        extra = {K_THR_KEY: res.k_cmd}
        plot = plot_thrust_map
        lines = [f"K_cmd = {res.k_cmd:.5g} ± {res.k_cmd_ci95:.2g} (m/s²)/unit (95 %), "
                 f"R² {res.r2:.3f}",
                 f"firmware K_thr = {K_THR_FIRMWARE:.4g}: ratio {res.k_cmd / K_THR_FIRMWARE:.4f}",
                 f"hover command = {res.hover_command:.0f} (mixer units, before the battery "
                 f"compensation)"]
        lines += _pwm_maps(log, args, summary)
    figures = [] if (args.no_plots or plot is None) else [str(p) for p in plot(res, out_dir)]
    summary["figures"] = figures
    summary["log"] = str(args.log)
    summary["logs"] = [str(x) for x in logs_given]
    if filt_note:
        summary["sensor_filter_note"] = filt_note
        lines.append(filt_note)
    if log.meta.extra.get("rate_note"):
        summary["rate_note"] = log.meta.extra["rate_note"]
        lines.append(log.meta.extra["rate_note"])
    if summary.get("gaps"):
        g = summary["gaps"]
        lines.append(f"gaps: {g['n_gaps']} ({g['missing_periods']} missing periods, "
                     f"{g['gap_time_s'] * 1e3:.0f} ms, longest {g['longest_gap_s'] * 1e3:.0f} "
                     f"ms) -> {g['n_segments']} segments, {g['segment_time_s']:.1f} s at "
                     f"{g['rate_hz']:g} Hz")
        if g.get("n_not_invertible_runs"):
            lines.append(f"  of which {g['n_dropped_record_runs']} runs of dropped records "
                         f"({g['dropped_records']} records) and {g['n_not_invertible_runs']} "
                         f"stretches ({g['not_invertible_s']:.2f} s) with a motor at 0 or "
                         f"65535 (command not invertible)")
    if (summary.get("inputs") or {}).get("rpm_columns"):
        lines.append("inputs: " + summary["inputs"]["method"])
    elif summary.get("inputs"):
        lines.append("inputs: commands reconstructed from " +
                     ", ".join(summary["inputs"]["pwm_columns"]) + " and " +
                     str(summary["inputs"]["vbat_column"]) +
                     " (inverse battery compensation + legacy mixer)")
    lines += [f"WARNING: {w}" for w in summary.get("warnings", [])]
    if tau_note:
        summary["tau_note"] = tau_note
    if args.params_out:
        p = paramfile.write_params(args.params_out, params, ci95=ci, not_uploadable=extra,
                                   source=str(args.log), estimator=verb,
                                   remove=summary.get("unidentifiable", []))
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


def _pwm_maps(log, args: argparse.Namespace, summary: dict) -> list[str]:
    """PWM-level maps beside K_cmd when the log has PWM and a battery column."""
    from cfindi.errors import EstimationError
    from cfindi.ident.motors import pwm_columns, vbat_series
    from cfindi.ident.pwm_map import estimate_pwm_maps

    if pwm_columns(log) is None or vbat_series(log) is None:
        return []
    try:
        r = estimate_pwm_maps(log, tau=args.tau, cutoff_hz=args.cutoff, rate_hz=args.rate,
                              t_span=_span(args), acc_lpf_hz=args.acc_lpf)
    except EstimationError as exc:
        return [f"PWM-level maps: not fitted ({exc})"]
    summary["pwm_maps"] = r.to_dict()
    out = [f"PWM-level maps (chosen by {r.to_dict()['criterion']}): hover PWM at "
           f"{r.vbat_mean:.2f} V " + ", ".join(
               f"{k} {v:.0f}" + (" <- chosen" if k == r.chosen else "")
               for k, v in r.hover_pwm.items()) + f"; flown median {r.hover_pwm_measured:.0f}"]
    return out + [f"WARNING: {w}" for w in r.warnings]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `estimate` sub-command."""
    p = sub.add_parser("estimate", help="estimate INDI parameters from a flight log",
                       description=__doc__.splitlines()[0])
    p.add_argument("verb", choices=["effectiveness", "actuator", "thrust-map", "simulate"],
                   help="an estimator, or 'simulate': fly the identification manoeuvre in the "
                        "simulator and write LOG")
    p.add_argument("log", nargs="+", help="flight log(s): cfindi CSV (+ .json sidecar), cfclient "
                   "CSVs (several files or a folder: merged on time), usdlog; thrust-map also "
                   "takes a thrust-stand CSV (for 'simulate': the log to write)")
    p.add_argument("--event", help="micro-SD log: the event to analyse (default: the one with "
                   "most records, usually fixedFrequency)")
    p.add_argument("--allow-truncated", action="store_true", help="use the complete records of "
                   "a micro-SD log that lacks its CRC trailer")
    p.add_argument("--bootstrap", type=int, default=200, help="effectiveness: block-bootstrap "
                   "replicates for the intervals (0 = Newey-West only)")
    p.add_argument("--method", choices=["auto", "steps", "rpm"], default="auto",
                   help="actuator: thrust steps (eq 3.11) or PWM -> RPM (RPM deck); auto: rpm "
                        "when the log has rpm.m1..m4. effectiveness: rpm = from measured rotor "
                        "speed (IV fit, Newey-West intervals); auto/steps = from PWM")
    p.add_argument("--mass", type=float, default=0.0347, help="thrust-stand map: vehicle mass "
                   "[kg] for the hover PWM (0.0347)")
    p.add_argument("--vbat", type=float, nargs="+", default=[3.6, 3.3],
                   help="thrust-stand map: battery voltages [V] for the hover PWM (3.6 3.3)")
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
    p.add_argument("--allow-gaps", action="store_true", help="(default now, kept for old "
                   "scripts) gaps split the log into segments that are analysed jointly")
    p.add_argument("--gyro-lpf", type=float, help="gyro low-pass of the logged rates [Hz] "
                   "(default: 80 for firmware-written logs (micro-SD, cfclient), none for "
                   "cfindi logs; 0 = none); the commands get the same filter")
    p.add_argument("--acc-lpf", type=float, help="accelerometer low-pass [Hz] (default: 30 "
                   "for firmware-written logs, none for cfindi logs; 0 = none); modelled in the "
                   "step fit and applied to the thrust command")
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
