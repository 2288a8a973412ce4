"""Several flights of one vehicle: combine per-flight estimates and flag disagreement.

Each flight gives a value v_i with a 95 % half-width c_i (σ_i = c_i/1.96). The combined value is
the inverse-variance weighted mean. Consistency is tested with Cochran's Q = Σ (v_i − v̄)²/σ_i²
against χ²(n − 1) at the 1 % level: flights that disagree beyond their own intervals (e.g. yaw
G1 = 0.116 ± 0.003, 0.070 ± 0.008 and −0.017 ± 0.005 on three real flights) are reported, and
the value is flagged not uploadable — something other than noise differs between them.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats

Z95 = 1.959963984540054


def combine_values(values: Sequence[float], ci95: Sequence[float]) -> dict:
    """Weighted mean, its 95 % half-width, Q, p-value and ``consistent`` of per-flight values."""
    v = np.asarray(values, dtype=float)
    s = np.asarray(ci95, dtype=float) / Z95
    ok = np.isfinite(v) & np.isfinite(s) & (s > 0)
    v, s = v[ok], s[ok]
    if v.size == 0:
        return {"value": float("nan"), "ci95": float("nan"), "n": 0, "consistent": False,
                "q": float("nan"), "p": float("nan")}
    w = 1.0 / s ** 2
    m = float(np.sum(w * v) / np.sum(w))
    se = math.sqrt(1.0 / float(np.sum(w)))
    q = float(np.sum(w * (v - m) ** 2))
    p = float(stats.chi2.sf(q, v.size - 1)) if v.size > 1 else 1.0
    return {"value": m, "ci95": Z95 * se, "n": int(v.size), "q": q, "p": p,
            "consistent": bool(p >= 0.01)}


def combine_flights(per_flight: Sequence[dict], names: Sequence[str]) -> dict:
    """Combine the ``firmware`` tables of several effectiveness results (their ``to_dict()``);
    returns ``{"firmware": {name: {...}}, "warnings": [...], "unidentifiable": [...]}``."""
    fw, warn, bad = {}, [], []
    for key in per_flight[0]["firmware"]:
        vals = [d["firmware"][key]["value"] for d in per_flight]
        cis = [d["firmware"][key]["ci95"] for d in per_flight]
        upl = [d["firmware"][key]["uploadable"] for d in per_flight]
        c = combine_values(vals, cis)
        c["per_flight"] = dict(zip(names, vals))
        c["uploadable"] = bool(c["consistent"] and all(upl) and c["value"] > 0)
        if not c["consistent"]:
            warn.append(f"{key}: the flights disagree beyond their intervals (" +
                        ", ".join(f"{v:.4g} ± {ci:.2g}" for v, ci in zip(vals, cis)) +
                        f"; Q = {c['q']:.1f}, p = {c['p']:.2g}); not uploadable")
        elif not all(upl):
            warn.append(f"{key}: unidentifiable in at least one flight; not uploadable")
        if not c["uploadable"]:
            bad.append(key)
        fw[key] = c
    return {"firmware": fw, "warnings": warn, "unidentifiable": bad}
