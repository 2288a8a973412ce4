"""`cfindi analyze disturbance LOG` and `cfindi analyze compare-pid`: disturbance rejection.

* ``disturbance LOG``: measured vs predicted (derived closed loop) vs reference vertical
  acceleration around mass steps (thesis Fig 4-2): NRMSE and recovery time per event, PNG.
  Mass steps come from the log's events or ``--mass/--t-on/--t-off``; the loop model from the
  sidecar (vehicle mass, controller) or the options.
* ``inner LOG``: closed-loop check of the uploaded g1 (roll, pitch): fits K = g1_true/g1_model
  of the derived inner loop to the logged ν and Ω̇ (cfindi.analysis.conformance).
* ``compare-pid``: simulate the firmware INDI and the firmware PID (and optionally the thesis
  INDI) under the same 5 g mass step and the same wind gust; peak deviation and recovery time.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cfindi.logs import read_log


def _disturbance(args: argparse.Namespace) -> int:
    from cfindi.analysis.disturbance import analyze_disturbance, model_from_log, plot_disturbance
    from cfindi.analysis.loops import AxisModel

    log = read_log(args.log)
    model, k0, mass = None, args.k0, args.vehicle_mass
    if mass is not None:
        log.meta.vehicle["mass"] = mass
    if any(v is not None for v in (args.filter_hz, args.filter_wn, args.alpha_model, args.tau)):
        base, k_auto, _ = model_from_log(log, tau=args.tau)
        kw = dict(base.__dict__)
        if args.filter_hz is not None:
            kw.update(filt_hz=args.filter_hz, wn=None)
        if args.filter_wn is not None:
            kw.update(wn=args.filter_wn, zeta=args.filter_zeta)
        if args.alpha_model is not None:
            kw["alpha_model"] = args.alpha_model
        model = AxisModel(**kw)
        k0 = k_auto if k0 is None else k0
    res = analyze_disturbance(log, model=model, K0=k0, mass_kg=args.mass, t_on=args.t_on,
                              t_off=args.t_off, tau=args.tau, ref_column=args.ref_column,
                              band=args.band)
    out_dir = Path(args.out) if args.out else Path(args.log).with_name(
        f"{Path(args.log).stem}-disturbance")
    summary = res.to_dict()
    summary["log"] = str(args.log)
    if not args.no_plots:
        summary["figures"] = [str(plot_disturbance(res, out_dir / "disturbance.png"))]
    if args.json:
        sys.stdout.write(json.dumps(summary, indent=2, default=float) + "\n")
    else:
        print(f"cfindi analyze disturbance: {args.log}")
        for e in res.events:
            print(f"  {e.kind} at {e.t:.3f} s: d = {e.d:+.3f} m/s², NRMSE {100 * e.nrmse:.2f} % "
                  f"(unfiltered {100 * e.nrmse_raw:.2f} %), recovery {e.recovery_s:.3f} s "
                  f"(predicted {e.recovery_pred_s:.3f} s)")
        for f in summary.get("figures", []):
            print(f"  figure: {f}")
    return 0


def _inner(args: argparse.Namespace) -> int:
    from cfindi.analysis.conformance import inner_conformance

    cand = None
    if args.candidate:
        from cfindi.ident.paramfile import read_params

        cand = read_params(args.candidate)
    res = inner_conformance(read_log(args.log), tau=args.tau, candidate=cand)
    rows = [r.__dict__ for r in res]
    if args.json:
        sys.stdout.write(json.dumps({"analysis": "inner-conformance", "log": str(args.log),
                                     "axes": rows}, indent=2, default=float) + "\n")
    else:
        print(f"cfindi analyze inner: {args.log}")
        for r in res:
            print(f"  {r.axis}: K̂ = g1_true/g1_model = {r.k_hat:.3f} -> g1 ≈ {r.g1_suggested:.5g} "
                  f"(in force {r.g1_model:.5g}); conformance NRMSE {100 * r.nrmse_designed:.1f} % "
                  f"designed, {100 * r.nrmse_fitted:.1f} % at K̂"
                  + (f", {100 * r.nrmse_candidate:.1f} % with {args.candidate}"
                     if args.candidate else ""))
    return 0


def _compare(args: argparse.Namespace) -> int:
    from cfindi.analysis.compare import compare_pid
    from cfindi.params import load_vehicle

    ctrls = ("indi", "pid") + (("thesis-indi",) if args.with_thesis else ())
    rep = compare_pid(load_vehicle(args.vehicle), controllers=ctrls, mass_kg=args.mass,
                      gust_mps=args.gust, gust_s=args.gust_duration, t_dist=args.t_dist,
                      duration=args.duration, seed=args.seed, out_dir=args.out)
    if args.json:
        sys.stdout.write(json.dumps(rep, indent=2, default=float) + "\n")
    else:
        print(f"cfindi analyze compare-pid: vehicle {args.vehicle}, {1000 * args.mass:.1f} g mass "
              f"step and {args.gust:.1f} m/s gust at t = {args.t_dist:.1f} s")
        for case, rows in rep["cases"].items():
            for k, m in rows.items():
                print(f"  {case:5s} {k:12s} peak {100 * m['peak_m']:6.2f} cm  recovery "
                      f"{m['recovery_s']:6.2f} s  rms {100 * m['rms_m']:5.2f} cm  {m['status']}")
        if args.out:
            print(f"  figures and logs in {args.out}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `analyze` sub-command."""
    p = sub.add_parser("analyze", help="disturbance-rejection analysis",
                       description=__doc__.splitlines()[0])
    sp = p.add_subparsers(dest="what", metavar="WHAT")
    d = sp.add_parser("disturbance", help="measured vs predicted vertical acceleration (Fig 4-2)")
    d.add_argument("log")
    d.add_argument("--json", action="store_true")
    d.add_argument("--out", help="directory for the figure")
    d.add_argument("--no-plots", action="store_true")
    d.add_argument("--mass", type=float, help="extra mass [kg] (if the log has no events)")
    d.add_argument("--t-on", type=float, help="time the mass is attached [s]")
    d.add_argument("--t-off", type=float, help="time the mass is removed [s]")
    d.add_argument("--vehicle-mass", type=float, help="vehicle mass [kg] (default: sidecar)")
    d.add_argument("--k0", type=float, help="true/modelled thrust-map ratio (default: sidecar)")
    d.add_argument("--tau", type=float, help="true actuator time constant [s]")
    d.add_argument("--alpha-model", type=float, help="controller actuator-model α")
    d.add_argument("--filter-hz", type=float, help="controller Butterworth cutoff [Hz]")
    d.add_argument("--filter-wn", type=float, help="controller filter ωn [rad/s] (thesis form)")
    d.add_argument("--filter-zeta", type=float, default=0.55, help="with --filter-wn")
    d.add_argument("--ref-column", help="reference acceleration column (NED z)")
    d.add_argument("--band", type=float, default=0.1, help="recovery band, fraction of |d|")
    d.set_defaults(func=_disturbance)
    i = sp.add_parser("inner", help="inner-loop conformance: is g1 right? (K̂ = true/model)")
    i.add_argument("log", help="firmware-INDI log with ctrlINDI.ang_accel_ref_* and rate_d[*]")
    i.add_argument("--tau", type=float, help="true actuator time constant [s]")
    i.add_argument("--candidate", help="parameter TOML (e.g. identified): how well would its "
                   "g1/g2 explain this flight")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=_inner)
    c = sp.add_parser("compare-pid", help="INDI vs cascaded PID under a mass step and a gust")
    c.add_argument("--vehicle", default="cf21")
    c.add_argument("--mass", type=float, default=0.005, help="mass step [kg] (5 g)")
    c.add_argument("--gust", type=float, default=3.0, help="gust amplitude [m/s] (north)")
    c.add_argument("--gust-duration", type=float, default=1.0, help="gust duration [s]")
    c.add_argument("--t-dist", type=float, default=4.0, help="disturbance start [s]")
    c.add_argument("--duration", type=float, default=12.0, help="simulated time [s]")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--with-thesis", action="store_true", help="also fly the thesis-form INDI")
    c.add_argument("--out", help="directory for figures and flight logs")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=_compare)
    p.set_defaults(func=lambda a: (p.print_help() or 2))
