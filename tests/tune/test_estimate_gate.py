"""The gate and the comparison of cfindi.tune (pure functions)."""
from __future__ import annotations

import math

import pytest

from cfindi.fw import ident_names as FN
from cfindi.tune.compare import compare
from cfindi.tune.estimate import Estimate, _gate, act_dyn_estimate, fw_updates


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


def test_tau_becomes_act_dyn_alpha_in_the_firmware_form():
    """act_dyn = α of the rotors' τ plus the 80 Hz gyro filter's group delay √2/(2π·80 Hz)
    = 2.81 ms (the firmware's actuator model has no delay term; docs/tune.md)."""
    up = fw_updates({"tau": _gate("tau", 0.045, 0.002, current=0.0625)})
    assert set(up) == set(FN.ACT_DYN)
    assert math.isclose(up[FN.ACT_DYN[0]], 1 - math.exp(-0.002 / 0.04781), rel_tol=1e-3)
    # significance is judged in that form: 45 ms ± 0.5 ms against a current 47.5 ms is
    # significant for the rotors, not for act_dyn (47.81 ms ± 0.5 ms contains 47.5 ms)
    t = _gate("tau", 0.045, 0.0005, current=0.0475)
    assert t.significant and not act_dyn_estimate(t).significant
    assert fw_updates({"tau": t}) == {}


def _rep(settle, dev):
    return {"steps": [{"title": "4:steps", "criteria": [{"criterion": "settles", "value": settle}]},
                      {"title": "5:disturb", "criteria": [{"criterion": "max_deviation x",
                                                          "value": dev}]}]}


def test_compare_needs_more_than_scatter():
    rows = compare(_rep(0.024, 0.040), _rep(0.011, 0.0385))
    assert [r["change"] for r in rows] == ["better", "same"]
    rows = compare(_rep(0.010, 0.030), _rep(0.030, 0.030))
    assert rows[0]["change"] == "worse"


def test_flights_combine_by_inverse_variance_when_consistent():
    from cfindi.tune.estimate import _combine

    a = _gate(FN.G1[0], 0.0070, 0.0004, current=0.0066)
    b = _gate(FN.G1[0], 0.0068, 0.0002, current=0.0066)
    c = _combine([a, b])
    # weights 1/σ² = 1 : 4 -> 0.0068 + 0.2 * 0.0002; half-width 1/sqrt(1/0.0004² + 1/0.0002²)
    assert math.isclose(c.value, 0.00684, rel_tol=1e-9)
    assert math.isclose(c.ci95, 1 / math.sqrt(0.0004 ** -2 + 0.0002 ** -2), rel_tol=1e-9)
    assert c.status == "ok" and "2 flights combined" in c.detail
    un = Estimate(FN.G1[0], math.nan, math.nan, "unidentifiable", 0.0066, "no data")
    assert _combine([a, un]) is a and _combine([un]) is un


def test_flights_that_disagree_widen_the_interval_to_their_scatter():
    """Two flights 3 % apart with ±0.1 % intervals each (the RPM-deck τ): the combined
    interval covers both (random effects), not the ±0.07 % inverse variance would give."""
    from cfindi.tune.estimate import _combine

    a = _gate("tau", 0.0620, 0.00006, current=0.0625)
    b = _gate("tau", 0.0602, 0.00006, current=0.0625)
    c = _combine([a, b])
    assert c.value == pytest.approx(0.0611, rel=1e-3)
    assert c.ci95 > 0.0009 and c.value - c.ci95 < 0.0602 and c.value + c.ci95 > 0.0620
    assert "between-flight sd" in c.detail


def test_refine_asks_one_more_flight_for_g1_wider_than_5_percent():
    from cfindi.tune.estimate import needs_reexcitation

    est = {FN.G1[0]: _gate(FN.G1[0], 0.0070, 0.0004, current=0.0066),    # ±5.7 %: ok, refine
           FN.G1[1]: _gate(FN.G1[1], 0.0070, 0.0003, current=0.0066),    # ±4.3 %
           FN.G2: _gate(FN.G2, 0.015, 0.003, current=4e-5)}              # ±20 % < 35 %
    assert est[FN.G1[0]].status == "ok"
    assert needs_reexcitation(est) == [FN.G1[0]]


def test_new_usd_log_is_the_file_that_appeared(tmp_path):
    from cfindi.logs.usdwriter import UsdStreamWriter
    from cfindi.tune.usd import new_log, snapshot

    (tmp_path / "config.txt").write_text("1\n")
    old = UsdStreamWriter(tmp_path / "log00", {"fixedFrequency": ["gyro.x"]})
    old.record("fixedFrequency", 0, [0.0])
    old.close()
    before = snapshot(tmp_path)
    assert new_log(tmp_path, before) is None            # nothing new: the radio log is used
    (tmp_path / "notes.txt").write_text("not a log")    # not µSD format: ignored
    w = UsdStreamWriter(tmp_path / "log01", {"fixedFrequency": ["gyro.x"]})
    w.record("fixedFrequency", 0, [0.0])
    w.close()
    assert new_log(tmp_path, before) == tmp_path / "log01"
    assert new_log(None, {}) is None


def test_runs_compare_means_against_their_spread():
    """Three flights a side: a mean improvement inside the flights' scatter is "same", one
    beyond the Welch 95 % half-width (and the 10 % / 5 mm minimum) is "better"."""
    from cfindi.tune.compare import compare_runs

    before = [_rep(s, 0.040) for s in (0.026, 0.030, 0.034)]    # sd 0.004
    noisy = [_rep(s, 0.040) for s in (0.005, 0.030, 0.040)]     # mean -0.005, sd 0.018
    clear = [_rep(s, 0.040) for s in (0.010, 0.011, 0.012)]     # mean -0.019
    r_noisy = compare_runs(before, noisy)[0]
    assert r_noisy["change"] == "same" and r_noisy["n_before"] == r_noisy["n_after"] == 3
    r_clear = compare_runs(before, clear)[0]
    assert r_clear["change"] == "better"
    assert r_clear["before"] == pytest.approx(0.030) and r_clear["after"] == pytest.approx(0.011)
    # the threshold is the Welch half-width here (larger than the 10 % / 5 mm minimum)
    assert r_clear["threshold"] == pytest.approx(r_clear["ci95_diff"]) and \
        r_clear["ci95_diff"] > 0.005
    # one flight a side: only the single-flight minimum (same rows as compare())
    one = compare_runs([_rep(0.024, 0.040)], [_rep(0.011, 0.0385)])
    assert [r["change"] for r in one] == ["better", "same"]
