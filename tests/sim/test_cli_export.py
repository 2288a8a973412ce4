"""`cfindi sim` CLI outputs, SimResult export and the flight-log format of simulated flights."""
from __future__ import annotations

import json

import numpy as np
import pytest

from cfindi.cli.main import main
from cfindi.logs import read_log
from cfindi.params import load_vehicle
from cfindi.sim.export import write_flight_log
from cfindi.sim.scenarios import run_scenario


def test_cli_hover_writes_csv_json_png(tmp_path, capsys):
    rc = main(["sim", "hover", "--duration", "1.0", "--out", str(tmp_path), "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["exit_status"] == "COMPLETE"
    for key in ("rms_tracking_error_m", "max_tilt_deg", "steps", "realtime_factor"):
        assert key in summary
    for name in ("hover.csv", "hover_flightlog.csv", "hover_flightlog.json", "hover_summary.json",
                 "hover_outer_fig3-2.png", "hover_inner_fig3-3.png"):
        assert (tmp_path / name).stat().st_size > 0
    header = (tmp_path / "hover.csv").read_text().splitlines()[0]
    assert "pos_n [m]" in header and "rotor_m1 [rad/s]" in header


def test_cli_montecarlo_and_bad_input(tmp_path, capsys):
    rc = main(["sim", "montecarlo", "--n", "4", "--duration", "2.5", "--out", str(tmp_path),
               "--json", "--no-figures"])
    s = json.loads(capsys.readouterr().out)
    assert rc == 0 and s["montecarlo"]["status_counts"]["COMPLETE"] == 4
    assert s["montecarlo"]["factors"]["mass_factor"]["n"] == 4
    assert 0.8 <= s["montecarlo"]["factors"]["mass_factor"]["min"] <= 1.2
    assert main(["sim", "hover", "--vehicle", "nope", "--out", str(tmp_path)]) == 2
    assert main(["sim", "hover", "--duration", "-1", "--out", str(tmp_path)]) == 2
    assert main(["sim", "hover", "--outer-rate", "300", "--out", str(tmp_path)]) == 2


def test_flight_log_in_firmware_units(tmp_path):
    v = load_vehicle("cf21")
    run = run_scenario("disturbance", v, duration=3.0)
    path = write_flight_log(run.result, v, tmp_path / "d.csv", "disturbance")
    log = read_log(path)
    assert len(log) == run.result.t.size
    assert np.nanmean(log["acc.z"][:200]) == pytest.approx(1.0, abs=0.01)   # g, FLU, at rest
    assert np.nanmean(log["stateEstimate.z"][:200]) == pytest.approx(1.0, abs=0.01)  # ENU up
    # battery-compensated hover command: motor PWM consistent with the plant's thrust map
    assert 30000 < np.nanmean(log["motor.m1"][:200]) < 50000
    assert [e["kind"] for e in log.meta.events] == ["mass_attach"]
    assert log.meta.truth["vehicle"]["mass"] == v.mass


def test_npz_roundtrip(tmp_path):
    v = load_vehicle("thesis")
    run = run_scenario("hover", v, duration=0.5)
    p = run.result.to_npz(tmp_path / "h.npz")
    z = np.load(p)
    np.testing.assert_array_equal(z["x"], run.result.x)
    assert json.loads(str(z["info"]))["controller"] == "thesis-indi"
