"""`cfindi bench NAME [--json]`: benchmarks with JSON output (never timed tests).

Each benchmark is a module ``cfindi.bench.<name>`` exposing
``add_arguments(parser)`` (optional) and ``run(args) -> dict`` returning JSON-serialisable
figures; every figure that has a target reports it next to the measured value.
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys

#: name -> module; ``all`` runs every one of them and adds the machine description.
BENCHMARKS: dict[str, str] = {
    "sim": "cfindi.bench.sim",
    "montecarlo": "cfindi.bench.sim_dask",
    "link": "cfindi.bench.link",
    "offboard": "cfindi.bench.offboard",
    "gui": "cfindi.bench.gui",
    "ident": "cfindi.bench.ident",
    "swarm": "cfindi.bench.swarm",
}


def _run_one(name: str, args: argparse.Namespace) -> dict:
    module = importlib.import_module(BENCHMARKS[name])
    return module.run(args)


def _cmd(args: argparse.Namespace) -> int:
    from cfindi.bench.machine import describe_machine

    names = list(BENCHMARKS) if args.name == "all" else [args.name]
    from cfindi.warmup import ensure_kernels

    ensure_kernels("bench")  # no benchmark may time a numba compilation
    report: dict = {"machine": describe_machine(), "benchmarks": {}}
    for name in names:
        try:
            report["benchmarks"][name] = _run_one(name, args)
        except ModuleNotFoundError as exc:
            report["benchmarks"][name] = {"error": f"not available: {exc}"}
        except Exception as exc:  # noqa: BLE001 - `all`: one failing benchmark keeps the others
            if args.name != "all":
                raise
            report["benchmarks"][name] = {"error": f"{type(exc).__name__}: {exc}"}
    if args.name == "all":  # figures next to their targets, same-run baseline ratios
        from cfindi.bench.report import build_report

        report = build_report(report)
    out = report if args.name == "all" else {"machine": report["machine"], **report["benchmarks"][args.name]}
    text = json.dumps(out, indent=2, default=float)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    if args.json or not args.out:
        sys.stdout.write(text + "\n")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `bench` sub-command."""
    p = sub.add_parser("bench", help="run benchmarks, print JSON")
    p.add_argument("name", choices=[*BENCHMARKS, "all"])
    p.add_argument("--json", action="store_true", help="print the JSON report (default if no --out)")
    p.add_argument("--out", help="also write the JSON report to this file")
    p.add_argument("--quick", action="store_true", help="shorter runs (less accurate figures)")
    for name, modname in BENCHMARKS.items():
        try:
            module = importlib.import_module(modname)
        except ModuleNotFoundError:
            continue
        if hasattr(module, "add_arguments"):
            module.add_arguments(p)
    p.set_defaults(func=_cmd)
