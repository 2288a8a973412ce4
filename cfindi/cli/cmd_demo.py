"""`cfindi demo`: the whole project in one command.

Loads (or, on a cold cache, compiles) the numba kernels first, then starts the mock Crazyflie in
its own process (``python -m cfindi.mock``: an ephemeral UDP port, real CRTP through cflib; a real
vehicle never shares the ground station's GIL) for each mode,
flies the demo mission (take-off, the thesis' position steps, the 5 g mass drop, landing) first
with the firmware INDI onboard, then with the thesis INDI outer loop on this computer (offboard),
and writes flight logs, JSON reports and plots into ``--out`` (default ``out/demo``), plus
``demo_report.json`` comparing both modes. Exit 0 when every criterion passed in both modes.
"""
from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

DEMO_MISSION = "data/demo.toml"


def load_demo_mission():
    """The packaged demo mission (identical to missions/demo.toml)."""
    from cfindi import tomlio
    from cfindi.mission.spec import mission_from_dict

    data = tomlio.load_resource("cfindi.mission", DEMO_MISSION, "demo mission")
    return mission_from_dict(data, source="demo.toml")


#: a mock process loads its (already cached) kernels and binds within seconds; generous for load
MOCK_START_TIMEOUT_S = 60.0


def run_demo(out: Path, modes: tuple[str, ...], *, seed: int = 1, quiet: bool = False) -> dict:
    """Fly the demo in each mode on a fresh mock process; returns the combined report."""
    from cfindi.cli.cmd_fly import fly
    from cfindi.warmup import ensure_kernels
    from cfindi.mock import MockProcess

    mission = load_demo_mission()
    combined: dict = {"mission": mission.name, "modes": {}}
    combined["kernels"] = ensure_kernels("demo")  # before any timed operation
    t0 = time.monotonic()
    for mode in modes:
        with MockProcess(controller=0, seed=seed, timeout=MOCK_START_TIMEOUT_S) as proc:
            if not quiet:
                print(f"\n=== {mode} INDI on the mock process {proc.uri} ===", flush=True)
            rep = fly(mission, uri=proc.uri, mode=mode, out=str(out), quiet=quiet)
        if not quiet:
            print("\n".join(rep.lines()), flush=True)
        combined["modes"][mode] = {
            "status": rep.status, "passed": rep.passed, "reason": rep.reason,
            "summary": rep.summary, "loop": rep.loop, "log": rep.log, "plots": rep.plots,
            "criteria": [{"step": s.title, **r.to_dict()} for s in rep.steps for r in s.results],
        }
    combined["passed"] = all(m["passed"] for m in combined["modes"].values())
    combined["wall_time_s"] = time.monotonic() - t0
    out.mkdir(parents=True, exist_ok=True)
    from cfindi.mission.report import _clean

    (out / "demo_report.json").write_text(json.dumps(_clean(combined), indent=2) + "\n")
    return combined


def _cmd(args: argparse.Namespace) -> int:
    logging.getLogger("cflib").setLevel(logging.CRITICAL)  # our errors say it once
    modes = ("onboard", "offboard") if args.mode == "both" else (args.mode,)
    out = Path(args.out)
    res = run_demo(out, modes, seed=args.seed)
    print("\n=== demo summary ===")
    for mode, r in res["modes"].items():
        s = r["summary"]
        lp = r.get("loop") or {}
        extra = (f", loop {lp.get('rate_hz', float('nan')):.1f} Hz, jitter p99 "
                 f"{lp.get('jitter_p99_ms', float('nan')):.2f} ms, latency p99 "
                 f"{lp.get('latency_p99_ms', float('nan')):.3f} ms") if lp else ""
        print(f"{mode:9s} {'PASS' if r['passed'] else 'FAIL'} ({r['status']}): hover max error "
              f"{s.get('hover_max_error_m', float('nan')):.3f} m, steps worst settled error "
              f"{s.get('steps_worst_settled_error_m', float('nan')):.3f} m, 5 g drop max deviation "
              f"{s.get('disturbance_max_deviation_m', float('nan')):.3f} m{extra}")
    print(f"reports, logs and plots in {out}/ ({res['wall_time_s']:.0f} s)")
    return 0 if res["passed"] else 1


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `demo` sub-command."""
    p = sub.add_parser("demo", help="fly the demo mission on the embedded mock in both modes")
    p.add_argument("--out", default="out/demo", help="output directory (default out/demo)")
    p.add_argument("--mode", choices=("both", "onboard", "offboard"), default="both")
    p.add_argument("--seed", type=int, default=1, help="mock noise seed")
    p.set_defaults(func=_cmd)
