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
    p.add_argument("--seed", type=int, default=0, help="noise / Monte Carlo seed")
    p.add_argument("--noise", choices=("crazyflie", "none"), default="crazyflie")
    p.add_argument("--wind", default="0,0,0", help="constant wind VN,VE,VD [m/s], world NED")
    p.add_argument("--out", default="sim_out", help="output directory")
    p.add_argument("--json", action="store_true", help="print the JSON summary")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=_cmd)
