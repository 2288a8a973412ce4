"""`cfindi fly MISSION --uri URI [--mode onboard|offboard] [--out DIR]`: fly a mission file.

Prints progress while flying; writes the flight log (cfindi.logs format, crash-safe), a JSON
report and PNG plots into ``--out``. Ctrl-C once: skip the remaining steps and land; twice:
emergency stop. Exit codes: 0 every criterion passed, 1 a criterion failed or the mission was
aborted/cancelled, 2 the mission file or the vehicle was refused (nothing flown).
"""
from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from pathlib import Path


def fly(mission, *, uri: str, mode: str | None, out: str | None, gains: str | None = None,
        quiet: bool = False):
    """Run ``mission`` with progress printing and Ctrl-C handling; returns the report."""
    from cfindi.mission.runner import MissionRunner

    logging.getLogger("cflib").setLevel(logging.CRITICAL)  # our errors say it once
    runner = MissionRunner(mission, uri=uri, mode=mode, out_dir=out, gains=gains)
    if not quiet:
        runner.progress.connect(lambda p: print(f"{p.t:7.2f}s  {p.text}", flush=True))
    hits = [0]

    def on_sigint(signum, frame) -> None:  # main thread; never blocks
        hits[0] += 1
        if hits[0] == 1:
            print("\nCtrl-C: landing (press again for an emergency stop)", flush=True)
            runner.cancel()
        else:
            print("\nEMERGENCY STOP", flush=True)
            runner.emergency_stop()

    main_thread = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, on_sigint) if main_thread else None
    try:
        runner.start()
        while runner._thread is not None and runner._thread.is_alive():
            runner._thread.join(0.2)
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, old)
    if main_thread:
        runner.save_plots()
    return runner.report


LOG_NAME = "fly.log"  #: the command's Python log in the output directory (tracebacks go here)


def _log_to_file(path: Path) -> logging.Handler:
    """Send the ``cfindi`` loggers (INFO and up, tracebacks included) to ``path`` only: the
    terminal gets the progress lines and one clear line per error."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handler = logging.FileHandler(path, encoding="utf-8")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    log = logging.getLogger("cfindi")
    handler.previous_level = log.level  # type: ignore[attr-defined]
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    return handler


def _stop_log(handler: logging.Handler) -> None:
    log = logging.getLogger("cfindi")
    log.removeHandler(handler)
    log.setLevel(getattr(handler, "previous_level", logging.NOTSET))
    handler.close()


def exit_code(report) -> int:
    if report.status in ("refused",):
        return 2
    return 0 if report.passed else 1


def _cmd(args: argparse.Namespace) -> int:
    from cfindi.mission.spec import load_mission
    from cfindi.swarm.spec import is_swarm_file

    if is_swarm_file(args.mission):  # one URI cannot fly several vehicles: say what can
        from cfindi.errors import ConfigError

        raise ConfigError(f"{args.mission} is a swarm mission ([[vehicles]]): fly it with "
                          f"`cfindi swarm {args.mission}` (each vehicle's URI is in the file)")
    mission = load_mission(args.mission, mode=args.mode)  # refused here (exit 2) before anything is sent
    from cfindi.link.backend import scheme_of

    scheme_of(args.uri)  # an unsupported URI: one clear LinkError (exit 2), not a traceback
    from cfindi.warmup import ensure_kernels

    ensure_kernels("fly")  # numba kernels loaded/compiled before the link opens
    out = args.out or str(Path("out") / mission.name)
    handler = _log_to_file(Path(out) / LOG_NAME)
    try:
        report = fly(mission, uri=args.uri, mode=args.mode, out=out, gains=args.gains)
    finally:
        _stop_log(handler)
    print("\n".join(report.lines()))
    if report.status == "refused":
        print(f"cfindi fly: refused: {report.reason}", file=sys.stderr)
    if report.log:
        print(f"flight log: {report.log}")
    print(f"details (warnings, tracebacks): {Path(out) / LOG_NAME}")
    print(f"report: {Path(out) / (mission.name + '_' + report.mode + '_report.json')}")
    return exit_code(report)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `fly` sub-command."""
    p = sub.add_parser("fly", help="fly a mission file (onboard or offboard INDI)")
    p.add_argument("mission", help="mission TOML (see missions/*.toml)")
    p.add_argument("--uri", required=True, help="udp://127.0.0.1:19850 (mock) or radio://0/80/2M")
    p.add_argument("--mode", choices=("onboard", "offboard"),
                   help="override the mission's mode")
    p.add_argument("--out", help="output directory (default out/<mission name>)")
    p.add_argument("--gains", help="offboard outer-loop gain set (cfindi/control/data/gains.toml;"
                                   " default: the mission's, else 'firmware_like')")
    p.set_defaults(func=_cmd)
