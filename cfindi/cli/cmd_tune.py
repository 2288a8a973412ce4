"""`cfindi tune --uri URI [--mode onboard|offboard] [--out DIR] [--yes] [--resume DIR] [--keep]`:
identify -> upload -> validate in one command (docs/tune.md). Exit 0 better (or nothing
significant to change), 1 not better / failed (previous parameters restored unless --keep),
2 refused."""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path


def _confirm(rows: list[dict]) -> bool:
    if not sys.stdin.isatty():
        print("no terminal to confirm the upload: use --yes", file=sys.stderr)
        return False
    return input("upload the proposed parameters? [y/N] ").strip().lower() in ("y", "yes")


def _usd_ready(folder: Path) -> None:
    if not sys.stdin.isatty():
        print(f"no terminal: not waiting for the µSD card's files in {folder}", file=sys.stderr)
        return
    input(f"landed. Copy the µSD card's log files into {folder}, then press Enter ")


def _run(args: argparse.Namespace) -> int:
    from cfindi.tune import TuneOptions, TuneRun
    from cfindi.warmup import ensure_kernels

    ensure_kernels("tune")  # before the first packet of the preflight
    out = Path(args.resume or args.out)
    run = TuneRun(TuneOptions(uri=args.uri, out=out, mode=args.mode, yes=args.yes,
                              keep=args.keep, resume=bool(args.resume),
                              reexcite=args.reexcite, validate_runs=args.validate_runs,
                              ident_flights=args.ident_flights,
                              usd=None if args.usd is None else Path(args.usd)),
                  confirm=_confirm, usd_ready=_usd_ready)
    run.progress.connect(lambda ev: print(ev.text, flush=True))
    old = signal.getsignal(signal.SIGINT)
    signal.signal(signal.SIGINT, lambda *_: (print("Ctrl-C: landing", flush=True), run.cancel()))
    try:
        rep = run.run()
    finally:
        signal.signal(signal.SIGINT, old)
    print(f"report: {out / 'tune_report.md'}")
    return rep.exit_code


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `tune` sub-command."""
    p = sub.add_parser("tune", help="identify, upload and validate INDI parameters in one go")
    p.add_argument("--uri", required=True, help="vehicle URI (udp://... for the mock)")
    p.add_argument("--mode", choices=("onboard", "offboard"), default="onboard")
    p.add_argument("--out", default="tune-out", help="output folder (state, logs, report)")
    p.add_argument("--yes", action="store_true", help="upload without asking")
    p.add_argument("--resume", metavar="DIR", help="continue the tune whose state is in DIR")
    p.add_argument("--keep", action="store_true",
                   help="keep the new parameters even when the validation is not better")
    p.add_argument("--reexcite", type=int, default=1,
                   help="extra identification flights for wide intervals (0..3, default 1)")
    p.add_argument("--usd", metavar="DIR",
                   help="the µSD deck's card folder: estimate from its 500 Hz log when the "
                        "vehicle has the deck (mock: its --usd-dir; real: copy the card's "
                        "files there when asked); else the 100 Hz radio log is used")
    p.add_argument("--ident-flights", type=int, default=2,
                   help="identification flights (1..3, default 2: their scatter enters the "
                        "intervals)")
    p.add_argument("--validate-runs", type=int, default=3,
                   help="validation flights before and after, compared as means against "
                        "their spread (1..5, default 3)")
    p.set_defaults(func=_run)
