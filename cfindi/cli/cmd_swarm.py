"""`cfindi swarm MISSION [--uri URI ...] [--mode M] [--out DIR]`: fly a swarm mission file.

Connects every vehicle of the file's ``[[vehicles]]`` (``--uri`` once per vehicle replaces the
file's URIs, in order), runs the preflight (shared link budget per radio, starts, separations)
and flies them together (docs/swarm.md). Ctrl-C once: every vehicle lands; twice: emergency stop
of every vehicle. Writes one flight log + report per vehicle into ``--out/<vehicle>/`` and the
swarm report (JSON + Markdown) into ``--out``. Exit codes as `cfindi fly`: 0 every criterion of
every vehicle passed, 1 a criterion failed or the mission was aborted/cancelled, 2 the mission
file or a vehicle was refused (nothing flown).
"""
from __future__ import annotations

import argparse
import logging
import signal
import threading
from pathlib import Path


def fly_swarm(swarm, *, uris: list[str] | None, mode: str | None, out: str | None,
              quiet: bool = False):
    """Run ``swarm`` with progress printing and Ctrl-C handling; returns the swarm report."""
    from cfindi.swarm.runner import SwarmRunner

    logging.getLogger("cflib").setLevel(logging.CRITICAL)
    runner = SwarmRunner(swarm, uris=uris, mode=mode, out_dir=out)
    if not quiet:
        runner.progress.connect(lambda name, p: print(
            f"{name:>6}  {p}" if isinstance(p, str) else f"{name:>6}  {p.t:7.2f}s  {p.text}",
            flush=True))
    hits = [0]

    def on_sigint(signum, frame) -> None:  # main thread; never blocks
        hits[0] += 1
        if hits[0] == 1:
            print("\nCtrl-C: landing every vehicle (press again for an emergency stop of all)",
                  flush=True)
            runner.cancel()
        else:
            print("\nEMERGENCY STOP (all vehicles)", flush=True)
            runner.emergency_stop()

    main_thread = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, on_sigint) if main_thread else None
    t = threading.Thread(target=runner.run, name="swarm", daemon=True)
    try:
        t.start()
        while t.is_alive():
            t.join(0.2)
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, old)
    if main_thread and out:
        for m in runner.members:
            m.save_plots()
    return runner.report


def exit_code(report) -> int:
    if report.status == "refused":
        return 2
    return 0 if report.passed else 1


def _cmd(args: argparse.Namespace) -> int:
    import sys

    from cfindi.link.backend import scheme_of
    from cfindi.swarm.spec import load_swarm_mission

    swarm = load_swarm_mission(args.mission)  # refused here (exit 2) before anything is sent
    uris = args.uri or None
    if uris is not None:
        swarm = swarm.with_uris(uris)
    for v in swarm.vehicles:
        scheme_of(v.uri)  # an unsupported URI: one clear LinkError (exit 2)
    from cfindi.warmup import ensure_kernels

    ensure_kernels("fly")
    out = args.out or str(Path("out") / swarm.name)
    report = fly_swarm(swarm, uris=None, mode=args.mode, out=out)
    print("\n".join(report.lines()))
    if report.status == "refused":
        print(f"cfindi swarm: refused: {report.reason}", file=sys.stderr)
    print(f"report: {Path(out) / (swarm.name + '_swarm_report.md')}")
    return exit_code(report)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `swarm` sub-command."""
    p = sub.add_parser("swarm", help="fly a swarm mission file: several vehicles at once")
    p.add_argument("mission", help="swarm mission TOML with [[vehicles]] (missions/swarm/*.toml)")
    p.add_argument("--uri", action="append",
                   help="vehicle URI, once per vehicle in file order (default: the file's)")
    p.add_argument("--mode", choices=("onboard", "offboard"),
                   help="override every vehicle's mode")
    p.add_argument("--out", help="output directory (default out/<mission name>)")
    p.set_defaults(func=_cmd)
