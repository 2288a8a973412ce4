"""act_dyn sweep on the lockstep heavy mock (docs/tune.md "act_dyn in the firmware's form"):
the validation mission flown with every act_dyn at the model time constant τ_model, g1/g2 at the
preset's truth (tests/tune/truth.py), a fresh mock per flight; per axis the model-following
error against the flight's own model and against H·A(45 ms)·ν, and ν − Ω̇_f.

    PYTHONPATH=. python tools/tune_act_dyn_sweep.py OUT 45,50,55,62.5 [--seeds 1 2]
"""
from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "tune"))
from truth import truth  # noqa: E402

from cfindi import tomlio  # noqa: E402
from cfindi.clock import LockstepClock  # noqa: E402
from cfindi.fw import ident_names as FN  # noqa: E402
from cfindi.mission import MissionRunner, mission_from_dict  # noqa: E402
from cfindi.mock import MockCrazyflie  # noqa: E402
from cfindi.params import load_vehicle  # noqa: E402
from cfindi.tune.compare import model_following_figures, tracking_figures  # noqa: E402
from cfindi.tune.pipeline import TuneOptions  # noqa: E402

logging.getLogger("cflib").setLevel(logging.CRITICAL)
TS = 0.002


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out", type=Path)
    ap.add_argument("taus_ms", help="comma-separated model time constants [ms]")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    a = ap.parse_args()
    tr = truth(load_vehicle("heavy"))
    a_true = 1.0 - math.exp(-TS / tr["tau"])
    validation = TuneOptions(uri="udp://x").validation
    for tau_ms in (float(x) for x in a.taus_ms.split(",")):
        alpha = 1.0 - math.exp(-TS / (tau_ms / 1e3))
        for seed in a.seeds:
            d = a.out / f"tau{tau_ms:g}_s{seed}"
            d.mkdir(parents=True, exist_ok=True)
            pf = d / "params.toml"
            vals = {**{n: tr[n] for n in FN.G1}, FN.G2: tr[FN.G2],
                    **{n: alpha for n in FN.ACT_DYN}}
            pf.write_text("".join(f'"{k}" = {v!r}\n' for k, v in vals.items()))
            data = tomlio.load_file(validation, "validation mission")
            data["mission"].update(params=str(pf), safety={"stale_s": 0.45})
            m = MockCrazyflie(port=0, speed="lockstep", vehicle="heavy", seed=seed)
            clk = LockstepClock()
            try:
                rep = MissionRunner(mission_from_dict(data, source=str(pf)), uri=m.uri,
                                    out_dir=d, clock=clk).run()
            finally:
                clk.detach()
                m.stop()
            if rep.status != "completed":
                raise SystemExit(f"{d}: flight {rep.status}: {rep.reason}")
            cut = {x: 8.0 for x in "pqr"}
            fig = {"own": model_following_figures(rep.log, {x: alpha for x in "pqr"}, cut),
                   "ideal": model_following_figures(rep.log, {x: a_true for x in "pqr"}, cut),
                   "track": tracking_figures(rep.log)}
            print(json.dumps({"tau_ms": tau_ms, "seed": seed,
                              **{k: {n[-1]: round(v, 4) for n, v in f.items()}
                                 for k, f in fig.items()}}), flush=True)


if __name__ == "__main__":
    main()
