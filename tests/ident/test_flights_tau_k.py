"""Issue 11: disagreement between flights is checked for τ and K_cmd too (not only G1/G2)."""
from __future__ import annotations

import json

import pytest

from cfindi.cli.main import main
from cfindi.fw.ident_names import ACT_DYN, K_THR_KEY
from cfindi.ident.paramfile import load
from cfindi.ident.synthlog import SynthTruth, real_shaped_log
from tests.ident.test_real_shaped import write_usd

T0 = SynthTruth()
#: another vehicle: slower motors, 15 % more thrust per command
T1 = SynthTruth(tau=0.05, k_cmd=T0.k_cmd * 1.15)


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    d = tmp_path_factory.mktemp("fl")
    same = [write_usd(real_shaped_log(s, duration=20.0)[0], d / f"a{s}.bin") for s in (3, 4)]
    other = write_usd(real_shaped_log(5, duration=20.0, truth=T1)[0], d / "b5.bin")
    return same, other


@pytest.mark.parametrize("verb, key, truth", [("actuator", "tau_s", T0.tau),
                                              ("thrust-map", "K_cmd", T0.k_cmd)])
def test_agreeing_flights_are_combined_and_written(flights, tmp_path, capsys, verb, key, truth):
    same, _ = flights
    pf = tmp_path / "p.toml"
    assert main(["estimate", verb, *map(str, same), "--json", "--params-out", str(pf)]) == 0
    d = json.loads(capsys.readouterr().out)
    c = d["combined"]
    assert c["n"] == 2 and c["consistent"] and c["uploadable"] and not d["unidentifiable"]
    assert c["value"] == pytest.approx(truth, rel=0.03)
    assert len(d["flights"]) == 2
    written = load(pf)
    if verb == "actuator":
        assert set(written["params"]) == set(ACT_DYN)
    else:
        assert written["not_uploadable"][K_THR_KEY] == pytest.approx(c["value"])


@pytest.mark.parametrize("verb, key", [("actuator", "tau_s"), ("thrust-map", "K_cmd")])
def test_disagreeing_flights_are_flagged_and_not_written(flights, tmp_path, capsys, verb, key):
    same, other = flights
    pf = tmp_path / "p.toml"
    if verb == "actuator":      # an older act_dyn is taken out, not kept beside the conflict
        from cfindi.ident.paramfile import write_params

        write_params(pf, {n: 0.03 for n in ACT_DYN}, estimator="earlier")
    assert main(["estimate", verb, str(same[0]), str(other), "--json",
                 "--params-out", str(pf)]) == 0
    d = json.loads(capsys.readouterr().out)
    c = d["combined"]
    assert not c["consistent"] and not c["uploadable"] and d["unidentifiable"] == [key]
    assert any("disagree" in w for w in d["warnings"])
    written = load(pf)
    assert not set(ACT_DYN) & set(written.get("params", {}))
    assert K_THR_KEY not in written.get("not_uploadable", {})
    assert main(["estimate", verb, str(same[0]), str(other)]) == 0
    assert "NOT WRITTEN (flights disagree)" in capsys.readouterr().out
