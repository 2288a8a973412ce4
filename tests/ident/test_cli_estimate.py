"""`cfindi estimate ...` end to end on a synthetic log file."""
from __future__ import annotations

import json

import pytest

from cfindi.cli.main import main
from cfindi.ident.paramfile import read_params
from cfindi.logs import write_log

from .synth import linear_log


@pytest.fixture(scope="module")
def logfile(tmp_path_factory):
    log = linear_log(tau=0.045, duration=10.0, seed=7)
    return write_log(tmp_path_factory.mktemp("cli") / "lin.csv", log.time, log.columns, log.meta)


def test_estimate_verbs_json_plots_and_params(logfile, capsys, tmp_path):
    pf = tmp_path / "ident.toml"
    assert main(["estimate", "actuator", str(logfile), "--json", "--out", str(tmp_path / "fig"),
                 "--params-out", str(pf)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["tau_fit_s"] == pytest.approx(0.045, rel=0.03)
    assert (tmp_path / "fig" / "actuator_steps.png").stat().st_size > 1000
    assert main(["estimate", "effectiveness", str(logfile), "--json", "--no-plots",
                 "--tau", str(d["tau_fit_s"]), "--params-out", str(pf)]) == 0
    e = json.loads(capsys.readouterr().out)
    assert e["firmware"]["ctrlINDI.g1_p"]["value"] == pytest.approx(0.0072, rel=0.03)
    assert main(["estimate", "thrust-map", str(logfile), "--no-plots", "--tau", "0.045"]) == 0
    assert "K_cmd = " in capsys.readouterr().out
    p = read_params(pf)
    assert set(p) == {"ctrlINDI.act_dyn_p", "ctrlINDI.act_dyn_q", "ctrlINDI.act_dyn_r",
                      "ctrlINDI.g1_p", "ctrlINDI.g1_q", "ctrlINDI.g1_r", "ctrlINDI.g2"}


def test_estimate_bad_log_exit_code(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,gyro.x\n0,1\n0.002,2\n")
    assert main(["estimate", "effectiveness", str(bad), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "no body-rate columns" in err
