"""Closing the loop: identified parameters uploaded to the simulated firmware INDI make the inner
loop conform to its design (K̂ ≈ 1); the firmware defaults do not (K̂ = g1_true/g1_default)."""
from __future__ import annotations

import pytest

from cfindi.analysis.conformance import inner_conformance
from cfindi.cli.main import main
from cfindi.ident.actuator import estimate_actuator
from cfindi.ident.effectiveness import estimate_effectiveness
from cfindi.ident.flight import simulate_identification, truth_values
from cfindi.ident.manoeuvres import identification_manoeuvre
from cfindi.ident.paramfile import read_params, write_params
from cfindi.logs import read_log
from cfindi.params import load_vehicle


def test_identified_parameters_verify_in_closed_loop(tmp_path, capsys):
    v = load_vehicle("cf21")
    truth = truth_values(v)
    man = identification_manoeuvre(v.mass * v.gravity, chirps=False)
    _, p0 = simulate_identification(v, tmp_path / "defaults.csv", seed=1, manoeuvre=man)
    log0 = read_log(p0)
    before = {c.axis: c for c in inner_conformance(log0)}
    for ax in "pq":
        ratio = truth[f"ctrlINDI.g1_{ax}"] / log0.meta.params[f"ctrlINDI.g1_{ax}"]
        assert before[ax].k_hat == pytest.approx(ratio, rel=0.05)
    assert before["q"].k_hat > 1.25                      # firmware default g1_q is 28 % low
    act = estimate_actuator(log0)
    eff = estimate_effectiveness(log0, tau=act.tau_fit)
    pf = write_params(tmp_path / "ident.toml", {**act.fw_params(), **eff.fw_params()})
    # yaw: the firmware's default g2 (4.3e-5) is far from this plant's spin-up torque
    assert before["r"].nrmse_designed > 0.2
    explained = {c.axis: c for c in inner_conformance(log0, candidate=read_params(pf))}
    assert explained["r"].nrmse_candidate < 0.1          # identified g1_r/g2 explain the flight
    _, p1 = simulate_identification(v, tmp_path / "identified.csv", seed=2, manoeuvre=man,
                                    params=read_params(pf))
    after = {c.axis: c for c in inner_conformance(read_log(p1))}
    for ax in "pqr":
        assert after[ax].k_hat == pytest.approx(1.0, abs=0.1)
    assert after["q"].nrmse_designed < 0.8 * before["q"].nrmse_designed
    assert after["r"].nrmse_designed < 0.1
    assert main(["analyze", "inner", str(p1)]) == 0
    assert "K̂ = g1_true/g1_model" in capsys.readouterr().out
