"""Disturbance rejection on simulated flights: measured vs the derived loop, INDI vs PID."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from cfindi.analysis.disturbance import analyze_disturbance, model_from_log
from cfindi.cli.main import main
from cfindi.dynamics.disturbances import Disturbance, Step
from cfindi.dynamics.sensors import SensorConfig
from cfindi.dynamics.state import hover_state
from cfindi.logs import read_log
from cfindi.params import load_vehicle
from cfindi.sim.export import write_flight_log
from cfindi.sim.simulate import hold_reference, simulate


def _fly(kind: str, vehicle_name: str, path, seed: int = 2):
    from cfindi.analysis.compare import make

    v = load_vehicle(vehicle_name)
    sens = SensorConfig.crazyflie()
    if kind != "thesis-indi":
        sens = dataclasses.replace(sens, rotor_measured=False)
    res = simulate(make(kind, v), v, duration=6.0, reference=hold_reference((0, 0, -1)),
                   x0=hover_state(v, (0, 0, -1)), sensors=sens, seed=seed,
                   disturbance=Disturbance(mass=(Step(2.0, 4.0, 0.005),)))
    return write_flight_log(res, v, path, "disturbance")


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("dist")
    return {"thesis": _fly("thesis-indi", "thesis", d / "thesis.csv"),
            "firmware": _fly("indi", "cf21", d / "fw.csv")}


@pytest.mark.parametrize("case", ["thesis", "firmware"])
def test_measured_follows_the_derived_loop(logs, case):
    res = analyze_disturbance(read_log(logs[case]))
    assert [e.kind for e in res.events] == ["attach", "detach"]
    for e in res.events:
        assert e.nrmse < 0.05                       # filtered, as the controller sees it
        assert e.nrmse_raw < 0.06                   # raw accelerometer (noise 0.027 m/s^2)
        assert 0.1 < e.recovery_s < 0.6             # thesis: "after approx. half a second"
        assert abs(e.recovery_s - e.recovery_pred_s) < 0.05
    assert res.events[0].d == pytest.approx(9.81 * 0.005 / (res.vehicle_mass + 0.005))


def test_a_wrong_loop_model_is_detected(logs):
    """The comparison can fail: a loop with the wrong actuator lag misses the measurement."""
    log = read_log(logs["firmware"])
    good, k0, _ = model_from_log(log)
    wrong = dataclasses.replace(good, tau_true=0.5 * good.tau_true)
    assert analyze_disturbance(log, model=wrong, K0=k0).nrmse > 3 * analyze_disturbance(log).nrmse


def test_cli_analyze_disturbance(logs, tmp_path, capsys):
    assert main(["analyze", "disturbance", str(logs["thesis"]), "--json", "--out",
                 str(tmp_path)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["nrmse_max"] < 0.05 and (tmp_path / "disturbance.png").stat().st_size > 1000


def test_indi_beats_pid_under_the_same_disturbances(tmp_path):
    from cfindi.analysis.compare import compare_pid

    rep = compare_pid(load_vehicle("cf21"), t_dist=3.0, duration=9.0, out_dir=tmp_path)
    m, g = rep["cases"]["mass"], rep["cases"]["gust"]
    assert m["indi"]["peak_m"] < 0.5 * m["pid"]["peak_m"]
    assert g["indi"]["peak_m"] < g["pid"]["peak_m"]
    assert np.isfinite(m["indi"]["recovery_s"])
    pid_rec = m["pid"]["recovery_s"]
    assert not np.isfinite(pid_rec) or m["indi"]["recovery_s"] < pid_rec
    assert (tmp_path / "compare_mass.png").exists() and (tmp_path / "gust_pid.csv").exists()


@pytest.fixture(scope="module")
def noise_free_thesis(tmp_path_factory):
    from cfindi.analysis.compare import make

    v = load_vehicle("thesis")
    res = simulate(make("thesis-indi", v), v, duration=4.5, reference=hold_reference((0, 0, -1)),
                   x0=hover_state(v, (0, 0, -1)), sensors=SensorConfig.ideal(),
                   disturbance=Disturbance(mass=(Step(1.5, 3.0, 0.005),)))
    return read_log(write_flight_log(res, v, tmp_path_factory.mktemp("nf") / "nf.csv"))


def test_which_loop_form_the_implementation_obeys(noise_free_thesis):
    """Noise-free thesis case: the derived form (no extra unit delay, F = H·A') is exact; the
    form with z⁻¹ in the measurement and model paths (Smeur/Volodscoi notation) is not."""
    log = noise_free_thesis
    m, k0, _ = model_from_log(log)
    exact = analyze_disturbance(log, model=m, K0=k0, window_s=1.2)
    delayed = analyze_disturbance(log, model=dataclasses.replace(m, meas_delay=1, model_delay=1),
                                  K0=k0, window_s=1.2)
    assert exact.nrmse < 0.002
    assert delayed.nrmse > 5 * exact.nrmse


def test_fully_analytic_prediction_with_the_outer_p_loops_closed(noise_free_thesis):
    """d -> v̇ with the velocity and position P loops closed (no logged reference at all)."""
    from cfindi.analysis.disturbance import vertical_acceleration
    from cfindi.analysis.loops import close_velocity_loop
    from cfindi.control.gains import load_gains

    log = noise_free_thesis
    m, k0, mass = model_from_log(log)
    g = load_gains("thesis")
    t, _ = log.uniform(["acc.z"], m.rate_hz)
    meas = m.filter_measurement(vertical_acceleration(log, t))
    d = 9.81 * 0.005 / (mass + 0.005)
    loop = dataclasses.replace(m, K=k0 * mass / (mass + 0.005)).loop()
    n = int(1.2 * m.rate_hz)
    pred = close_velocity_loop(loop, k_v=g.k_v[2], k_p=g.k_xi[2]).step(n) * d
    pred_f = m.filter_measurement(np.r_[np.zeros(50), pred])[50:]
    k = int(np.searchsorted(t, 1.5 + 1e-9))
    err = meas[k:k + n] - meas[k - 50:k].mean() - pred_f
    assert np.sqrt(np.mean(err ** 2)) / d < 0.005


def test_mass_schedule_from_options_and_missing_events(logs):
    from cfindi.errors import EstimationError

    log = read_log(logs["firmware"])
    auto = analyze_disturbance(log)
    log.meta.events = []
    with pytest.raises(EstimationError, match="no mass_attach/mass_remove events"):
        analyze_disturbance(log)
    manual = analyze_disturbance(log, mass_kg=0.005, t_on=2.0, t_off=4.0)
    assert [e.nrmse for e in manual.events] == pytest.approx([e.nrmse for e in auto.events])
