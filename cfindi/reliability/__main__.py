"""Long runs of the reliability campaign (documented in docs/reliability.md).

    python -m cfindi.reliability fuzz --packets 100000 [--seed 7]
    python -m cfindi.reliability faults [--mode onboard|offboard|both] [--window 5]
    python -m cfindi.reliability soak --duration 600 [--loss 0.05] [--out out/soak]
    python -m cfindi.reliability kill [--mode offboard] [--out out/kill]

Each prints a JSON report (also written with ``--json-out FILE``) and exits 0 when its checks pass.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
import tempfile
import warnings


def _fuzz(a) -> tuple[dict, bool]:
    from cfindi.reliability.fuzz import run_fuzz

    r = run_fuzz(a.packets, seed=a.seed)
    return r, bool(r["pass"] and r["takeoff_altitude_after_m"] > 0.3)


def _faults(a) -> tuple[dict, bool]:
    from cfindi.reliability.faults import ABORT_CASES, HOVER_LIMIT_M, run_abort, run_degraded

    modes = ("onboard", "offboard") if a.mode == "both" else (a.mode,)
    out: dict = {}
    ok = True
    for mode in modes:
        d = run_degraded(mode, window_s=a.window)
        out[f"{mode}/degraded"] = d
        ok &= d["status"] == "completed" and all(
            w["max_dev_m"] < HOVER_LIMIT_M for w in d["windows"].values())
        for case in ABORT_CASES:
            r = run_abort(mode, case)
            out[f"{mode}/{case}"] = r
            ok &= (r["status"] == "aborted" and r["final"]["locked"] and not any(r["final"]["pwm"])
                   and not r["threads_left"] and r["sockets_left"] == 0)
    return out, bool(ok)


def _soak(a) -> tuple[dict, bool]:
    from cfindi.reliability.soak import run_soak

    out = a.out or tempfile.mkdtemp(prefix="cfindi-soak-")
    r = run_soak(a.duration, out, loss_out=a.loss, warmup_frac=a.warmup)
    r["out"] = out
    ok = (r["status"] == "completed" and r["threads_max"] == r["threads_min"]
          and r["log_rows"] == r["recorder_rows"] and r["log_lost_frames"] <= r["mock_dropped_out"])
    return r, bool(ok)


def _kill(a) -> tuple[dict, bool]:
    from cfindi.reliability.kill import run_kill

    r = run_kill(a.out or tempfile.mkdtemp(prefix="cfindi-kill-"), mode=a.mode)
    ok = (r["log_last_row_before_kill_s"] < 1.0 and r["final"]["locked"]
          and not any(r["final"]["pwm"]))
    return r, bool(ok)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m cfindi.reliability", description=__doc__)
    sub = p.add_subparsers(dest="what", required=True)
    f = sub.add_parser("fuzz", help="fuzz the mock over UDP, then check it still works")
    f.add_argument("--packets", type=int, default=100000)
    f.add_argument("--seed", type=int, default=7)
    g = sub.add_parser("faults", help="link faults in both flight modes")
    g.add_argument("--mode", choices=("onboard", "offboard", "both"), default="both")
    g.add_argument("--window", type=float, default=5.0, help="seconds per degraded window")
    s = sub.add_parser("soak", help="a long offboard mission with leak accounting")
    s.add_argument("--duration", type=float, default=600.0, help="mission window [s]")
    s.add_argument("--loss", type=float, default=0.05, help="injected downlink loss")
    s.add_argument("--warmup", type=float, default=0.4,
                   help="fraction of the window before growth is measured (bounded buffers "
                        "fill within 200 s)")
    s.add_argument("--out", help="directory for the flight log")
    k = sub.add_parser("kill", help="SIGKILL cfindi fly mid-mission")
    k.add_argument("--mode", choices=("onboard", "offboard"), default="offboard")
    k.add_argument("--out", help="directory for the flight log")
    for q in (f, g, s, k):
        q.add_argument("--json-out", help="also write the JSON report here")
    a = p.parse_args(argv)
    logging.getLogger("cflib").setLevel(logging.ERROR)
    warnings.simplefilter("ignore", DeprecationWarning)
    import cflib.crtp

    cflib.crtp.init_drivers()
    rep, ok = {"fuzz": _fuzz, "faults": _faults, "soak": _soak, "kill": _kill}[a.what](a)
    rep = {"what": a.what, "pass": ok, "report": rep}
    text = json.dumps(rep, indent=2, default=str)
    if a.json_out:
        with open(a.json_out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    print(text)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
