"""The gate and the comparison of cfindi.tune (pure functions)."""
from __future__ import annotations

import math

from cfindi.fw import ident_names as FN
from cfindi.tune.compare import compare
from cfindi.tune.estimate import Estimate, _gate, fw_updates


def test_interval_containing_current_is_not_significant():
    e = _gate(FN.G1[0], 0.0070, 0.0003, current=0.0071)
    assert e.status == "ok" and not e.significant and e.proposed == 0.0071
    f = _gate(FN.G1[0], 0.0060, 0.0003, current=0.0071)
    assert f.significant and f.proposed == 0.0060


def test_wide_and_unidentifiable_keep_current():
    wide = _gate(FN.G1[0], 0.0070, 0.0020, current=0.0050)    # ±29 % > 10 %
    assert wide.status == "wide" and wide.proposed == 0.0050
    un = Estimate("tau", math.nan, math.nan, "unidentifiable", 0.0625, "0 steps")
    assert not un.significant and un.proposed == 0.0625
    assert fw_updates({"tau": un, FN.G1[0]: wide}) == {}


def test_tau_becomes_act_dyn_alpha():
    up = fw_updates({"tau": _gate("tau", 0.045, 0.002, current=0.0625)})
    assert set(up) == set(FN.ACT_DYN)
    assert math.isclose(up[FN.ACT_DYN[0]], 1 - math.exp(-0.002 / 0.045), rel_tol=1e-3)


def _rep(settle, dev):
    return {"steps": [{"title": "4:steps", "criteria": [{"criterion": "settles", "value": settle}]},
                      {"title": "5:disturb", "criteria": [{"criterion": "max_deviation x",
                                                          "value": dev}]}]}


def test_compare_needs_more_than_scatter():
    rows = compare(_rep(0.024, 0.040), _rep(0.011, 0.0385))
    assert [r["change"] for r in rows] == ["better", "same"]
    rows = compare(_rep(0.010, 0.030), _rep(0.030, 0.030))
    assert rows[0]["change"] == "worse"
