"""`cfindi sim SCENARIO`: closed-loop simulation with CSV/flight log, JSON summary and figures.

Exit code 0 when the run completed (every vehicle), 1 when a vehicle diverged/crashed/NaN,
2 for bad input (library ConfigError, handled by cfindi.cli.main).
"""
from __future__ import annotations

import argparse
import json
import sys


def _cmd(args: argparse.Namespace) -> int:
    from cfindi.dynamics.sensors import SensorConfig
    from cfindi.params import load_vehicle
    from cfindi.sim.report import write_outputs
    from cfindi.sim.scenarios import run_scenario

    vehicle_name = args.vehicle or ("cf21" if args.controller == "firmware" else "thesis")
    vehicle = load_vehicle(vehicle_name, args.vehicle_file)
    sensors = SensorConfig.crazyflie() if args.noise == "crazyflie" else SensorConfig.ideal()
    try:
        wind = tuple(float(v) for v in args.wind.split(","))
    except ValueError:
        wind = ()
    if len(wind) != 3:
        from cfindi.errors import ConfigError

        raise ConfigError(f"--wind needs three comma-separated numbers VN,VE,VD, got {args.wind!r}")
    if args.scenario == "montecarlo" and (args.dask is not None or args.chunk):
        return _montecarlo_chunked(args, vehicle, sensors, wind)
    run = run_scenario(args.scenario, vehicle, args.controller, duration=args.duration,
                       outer_rate_hz=args.outer_rate, sensors=sensors, seed=args.seed, n=args.n,
                       plant_rate_hz=args.plant_rate, wind=wind)
    summary = write_outputs(run, vehicle, args.out, make_figures=not args.no_figures)
    if args.json:
        sys.stdout.write(json.dumps(summary, indent=2, default=float) + "\n")
    else:
        print(f"{args.scenario} on {vehicle.name} with {args.controller}: {summary['exit_status']}"
              f" (real-time factor {summary.get('realtime_factor') or 0:.0f}x)")
        for f in summary["files"]:
            print(f"  wrote {f}")
    return 0 if summary["exit_status"] == "COMPLETE" else 1


def _montecarlo_chunked(args: argparse.Namespace, vehicle, sensors, wind) -> int:
    """Chunked Monte Carlo (cfindi.sim.montecarlo): in process, or on Dask with --dask."""
    from pathlib import Path

    import numpy as np

    from cfindi.errors import ConfigError
    from cfindi.sim import montecarlo as mc

    if args.controller != "thesis":
        raise ConfigError("the chunked Monte Carlo (--dask/--chunk) runs the thesis controller")
    kw = {} if args.duration is None else {"duration": args.duration}
    spec = mc.MonteCarloSpec(vehicle, n=args.n, seed=args.seed, sensors=sensors, wind=wind,
                             plant_rate_hz=args.plant_rate, **kw)

    def progress(done: int, total: int) -> None:
        sys.stderr.write(f"\rmontecarlo: {done}/{total} chunks")
        sys.stderr.flush()
        if done == total:
            sys.stderr.write("\n")

    dask = False if args.dask is None else (True if args.dask == "local" else args.dask)
    res, info = mc.run(spec, chunk=args.chunk or 2000, dask=dask, progress=progress,
                       workers=args.dask_workers)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "montecarlo_vehicles.npz", **res)
    summary = mc.summary(res, info)
    path = out / "montecarlo_summary.json"
    path.write_text(json.dumps(summary, indent=2, default=float) + "\n", encoding="utf-8")
    if args.json:
        sys.stdout.write(json.dumps(summary, indent=2, default=float) + "\n")
    else:
        print(f"montecarlo n={spec.n} ({info['executor']}, {info['chunks']} chunks): "
              f"{summary['status_counts']}, {info['vehicle_steps_per_s']:.3g} vehicle-steps/s")
        print(f"  wrote {out / 'montecarlo_vehicles.npz'}\n  wrote {path}")
    return 0 if summary["status_counts"]["COMPLETE"] == spec.n else 1


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `sim` sub-command."""
    from cfindi.sim.scenarios import SCENARIOS

    p = sub.add_parser("sim", help="closed-loop simulation scenarios (thesis figures, metrics)")
    p.add_argument("scenario", choices=SCENARIOS)
    p.add_argument("--vehicle", help="vehicle name from vehicles.toml (default: thesis, or cf21 "
                                     "for --controller firmware)")
    p.add_argument("--vehicle-file", help="alternative vehicles TOML file")
    p.add_argument("--controller", choices=("thesis", "firmware"), default="thesis")
    p.add_argument("--duration", type=float, help="simulated time [s] (scenario default)")
    p.add_argument("--outer-rate", type=float, help="outer-loop rate [Hz] (thesis controller: "
                                                    "500 or a divisor, e.g. 100)")
    p.add_argument("--plant-rate", type=float, default=1000.0, help="plant RK4 rate [Hz]")
    p.add_argument("--n", type=int, default=100, help="montecarlo: number of vehicles")
    p.add_argument("--dask", nargs="?", const="local", metavar="ADDRESS",
                   help="montecarlo: run in chunks on the Dask scheduler at ADDRESS "
                        "(tcp://host:8786), or on a local cluster when no address is given")
    p.add_argument("--dask-workers", type=int, default=2,
                   help="montecarlo --dask without address: local worker processes")
    p.add_argument("--chunk", type=int, default=0,
                   help="montecarlo: vehicles per chunk; with or without --dask it selects the "
                        "chunked run (per-vehicle seeds, same numbers in process and on Dask)")
    p.add_argument("--seed", type=int, default=0, help="noise / Monte Carlo seed")
    p.add_argument("--noise", choices=("crazyflie", "none"), default="crazyflie")
    p.add_argument("--wind", default="0,0,0", help="constant wind VN,VE,VD [m/s], world NED")
    p.add_argument("--out", default="sim_out", help="output directory")
    p.add_argument("--json", action="store_true", help="print the JSON summary")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=_cmd)
