"""g2 sweep on the lockstep heavy mock (docs/tune.md "What the firmware's g2 is"): the yaw
inner-loop tracking rms(nu_r - Omega_dot_f,r) and a yaw step response per firmware g2 value,
every other INDI parameter at the preset's truth (tests/tune/truth.py), fresh mock per flight.

    PYTHONPATH=. python tools/tune_g2_sweep.py OUT [--seeds 1 2 3] [--g2 0 4.35e-5 ...]
"""
from __future__ import annotations

import argparse
import csv
import json
import logging
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "tune"))
from truth import truth  # noqa: E402

from cfindi.clock import LockstepClock  # noqa: E402
from cfindi.fw import ident_names as FN  # noqa: E402
from cfindi.mission import MissionRunner, mission_from_dict  # noqa: E402
from cfindi.mock import MockCrazyflie  # noqa: E402
from cfindi.params import load_vehicle  # noqa: E402
from cfindi.tune.compare import FOLLOW, model_following_figures  # noqa: E402

logging.getLogger("cflib").setLevel(logging.CRITICAL)
TS = 0.002
YAW_STEP = 0.5   # rad
HOLD = 2.5       # s per yaw step


def mission(params: Path, yaw_steps: int) -> dict:
    steps = [{"type": "arm"}, {"type": "takeoff", "height": 0.5, "duration": 1.2, "hold": 0.8},
             {"type": "hover", "duration": 1.0}]
    yaws = [YAW_STEP, 0.0, -YAW_STEP, 0.0][:yaw_steps]
    steps += [{"type": "goto", "pos_ned": [0.0, 0.0, -0.5], "yaw": y, "duration": HOLD}
              for y in yaws]
    steps += [{"type": "land", "duration": 1.2}]
    return {"mission": {"name": "g2_sweep", "mode": "onboard", "params": str(params),
                        "safety": {"stale_s": 0.45},
                        "log": [FN.RPY[2], *FN.NU, *FN.RATE_D]},
            "steps": steps}


def step_metrics(t, yaw, t0, y0, y1) -> dict:
    """Rise 10-90 %, overshoot [fraction of the step], 5 % settling time [s] of one yaw step."""
    sel = (t >= t0) & (t < t0 + HOLD)
    tt, y = t[sel] - t0, (yaw[sel] - y0) / (y1 - y0)
    i10 = np.argmax(y >= 0.1)
    i90 = np.argmax(y >= 0.9)
    out = np.abs(y - 1.0) > 0.05
    settle = tt[np.nonzero(out)[0][-1] + 1] if out.any() and out.nonzero()[0][-1] + 1 < len(tt) \
        else (0.0 if not out.any() else math.nan)
    return {"rise": float(tt[i90] - tt[i10]), "overshoot": float(max(0.0, y.max() - 1.0)),
            "settle": float(settle)}


def fly(g2: float, seed: int, out: Path, base: dict, yaw_steps: int) -> dict:
    """One flight with ``g2`` and the other parameters ``base``: its yaw figures."""
    out.mkdir(parents=True, exist_ok=True)
    pf = out / "params.toml"
    pf.write_text("".join(f'"{k}" = {v!r}\n' for k, v in {**base, FN.G2: g2}.items()))
    m = MockCrazyflie(port=0, speed="lockstep", vehicle="heavy", seed=seed)
    clk = LockstepClock()
    try:
        rep = MissionRunner(mission_from_dict(mission(pf, yaw_steps), source=str(pf)), uri=m.uri,
                            out_dir=out, clock=clk).run()
    finally:
        clk.detach()
        m.stop()
    if rep.status != "completed":
        raise SystemExit(f"{out}: flight {rep.status}: {rep.reason}")
    with open(rep.log) as f:
        rows = list(csv.DictReader(f))
    col = lambda n: np.array([float(r[n]) if r.get(n) not in (None, "") else math.nan
                              for r in rows])
    t, nu, wd = col("time"), col(FN.NU[2]), col(FN.RATE_D[2])
    yaw = -np.radians(col(FN.RPY[2]))          # firmware ENU degrees -> NED rad
    gotos = [s for s in rep.to_dict()["steps"] if s["type"] == "goto"]
    targets = [YAW_STEP, 0.0, -YAW_STEP, 0.0][:yaw_steps]
    sel = (t >= gotos[0]["t_start"] - 1.0) & (t <= gotos[-1]["t_end"]) & np.isfinite(nu + wd)
    res = {"g2": g2, "seed": seed, "rms_r": float(np.sqrt(np.mean((nu[sel] - wd[sel]) ** 2))),
           "steps": []}
    alpha = base[FN.ACT_DYN[2]]
    mf = model_following_figures(rep.log, {a: alpha for a in "pqr"}, {a: 8.0 for a in "pqr"})
    res["follow_r"] = mf.get(f"{FOLLOW} r", math.nan)
    hov = (t >= gotos[0]["t_start"] - 1.0) & (t < gotos[0]["t_start"]) & np.isfinite(nu + wd)
    res["rms_r_hover"] = float(np.sqrt(np.mean((nu[hov] - wd[hov]) ** 2)))
    for s, y1 in zip(gotos, targets):
        y0 = float(np.median(yaw[(t > s["t_start"] - 0.3) & (t <= s["t_start"])]))
        res["steps"].append(step_metrics(t, yaw, s["t_start"], y0, y1))
    for k in ("rise", "overshoot", "settle"):
        res[k] = float(np.mean([x[k] for x in res["steps"]]))
    return res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out", type=Path)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--g2", type=float, nargs="+", default=None)
    ap.add_argument("--yaw-steps", type=int, default=4)
    a = ap.parse_args()
    tr = truth(load_vehicle("heavy"))
    alpha = 1.0 - math.exp(-TS / tr["tau"])
    base = {**{n: tr[n] for n in FN.G1}, **{n: alpha for n in FN.ACT_DYN}}
    g2s = a.g2 or [0.0, 4.3475e-5, tr[FN.G2] * alpha, 0.00375, 0.0075, tr[FN.G2], 0.015]
    print("truth", {k: round(v, 8) for k, v in tr.items()}, "alpha", alpha)
    for g2 in g2s:
        for seed in a.seeds:
            res = fly(g2, seed, a.out / f"g2_{g2:.3g}_s{seed}", base, a.yaw_steps)
            print(json.dumps(res), flush=True)


if __name__ == "__main__":
    main()
