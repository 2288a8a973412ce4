"""`cfindi log info FILE...`: look at a log before estimating from it.

Prints format, events (micro-SD), variables, rate, duration, gaps, battery range and which
estimators the log can feed (and why not); ``--json`` for the same as JSON.
"""
from __future__ import annotations

import argparse
import json
import sys


def _info(args: argparse.Namespace) -> int:
    from cfindi.logs.info import log_info

    out = [log_info(p, event=args.event) for p in args.files]
    if args.json:
        sys.stdout.write(json.dumps(out if len(out) > 1 else out[0], indent=2, default=float)
                         + "\n")
        return 0
    for d in out:
        print(f"{d['path']}: {d['format']}" + (" (TRUNCATED)" if d["truncated"] else ""))
        if d.get("events"):
            print("  events: " + ", ".join(f"{k} ({n} records)" for k, n in d["events"].items())
                  + f"; analysed: {d['event']}")
            for k, e in d.get("event_info", {}).items():
                if k != d["event"] and e["records"]:      # the others, e.g. estPose (mocap)
                    print(f"    {k}: {e['records']} records at {e['rate_hz']:.4g} Hz over "
                          f"{e['duration_s']:.2f} s: {', '.join(e['variables'])}")
        print(f"  {len(d['variables'])} variables: {', '.join(d['variables'])}")
        print(f"  {d['rows']} rows, {d['duration_s']:.2f} s, {d['rate_hz']:.4g} Hz")
        g = d["gaps"]
        print(f"  gaps: {g['n_gaps']} ({g['missing_periods']} missing periods, "
              f"{g['gap_time_s'] * 1e3:.0f} ms, longest {g['longest_gap_s'] * 1e3:.0f} ms)")
        if d.get("battery_v"):
            b = d["battery_v"]
            print(f"  battery: {b[0]:.3f} -> {b[1]:.3f} V (min {b[2]:.3f} V)")
        for k, why in d["channel_faults"].items():
            print(f"  FAULTY CHANNEL {k}: {why}")
        for est, (ok, why) in d["estimators"].items():
            print(f"  {est:14s} {'yes' if ok else 'no '}  {why}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `log` sub-command."""
    p = sub.add_parser("log", help="inspect flight logs", description=__doc__.splitlines()[0])
    lsub = p.add_subparsers(dest="log_verb", metavar="VERB", required=True)
    q = lsub.add_parser("info", help="format, variables, rate, gaps, battery, usable estimators")
    q.add_argument("files", nargs="+", help="log files (cfindi CSV, cfclient CSV, micro-SD)")
    q.add_argument("--event", help="micro-SD log: event to describe (default: most records)")
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=_info)
