"""Acceptance: estimators on simulated identification flights (cfindi.sim, firmware INDI,
realistic sensor noise) recover the plant's true values, for the default and a modified vehicle."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.dynamics.plant import derivatives, forces_moments
from cfindi.dynamics.state import hover_state
from cfindi.ident.actuator import estimate_actuator
from cfindi.ident.effectiveness import estimate_effectiveness
from cfindi.ident.flight import simulate_identification, truth_values
from cfindi.ident.thrust_map import estimate_thrust_map
from cfindi.logs import read_log
from cfindi.params import load_vehicle


def _modified():
    v = load_vehicle("cf21")
    inertia = tuple(tuple(1.15 * x for x in row) for row in v.inertia)
    return v.with_(motor_tau=0.045, mass=0.033, inertia=inertia,
                   rotor_inertia=1.5 * v.rotor_inertia)


VEHICLES = {"default": lambda: load_vehicle("cf21"), "modified": _modified}


@pytest.fixture(scope="module", params=list(VEHICLES))
def flight(request, tmp_path_factory):
    v = VEHICLES[request.param]()
    res, path = simulate_identification(v, tmp_path_factory.mktemp("idf") / "ident.csv", seed=11)
    assert res.overall_status.name == "COMPLETE"
    assert np.max(res.pos[:, 2]) < -0.3          # never near the floor (NED z)
    log = read_log(path)
    act = estimate_actuator(log)
    eff = estimate_effectiveness(log, tau=act.tau_fit)
    thr = estimate_thrust_map(log, tau=act.tau_fit)
    return request.param, truth_values(v), act, eff, thr


def test_modified_truth_differs_from_default():
    a, b = truth_values(load_vehicle("cf21")), truth_values(_modified())
    for k in ("ctrlINDI.g1_p", "ctrlINDI.g1_r", "G2_si", "tau", "K_cmd"):
        assert abs(b[k] / a[k] - 1) > 0.1, k


def test_actuator_time_constant(flight):
    _, truth, act, _, _ = flight
    assert len(act.steps) >= 10
    assert act.tau_fit == pytest.approx(truth["tau"], rel=0.03)
    assert act.tau_63 == pytest.approx(truth["tau"], rel=0.10)


def test_effectiveness_g1_g2(flight):
    _, truth, _, eff, _ = flight
    for ax in "pqr":
        assert eff.axis(ax).g1 == pytest.approx(truth[f"ctrlINDI.g1_{ax}"], rel=0.05), ax
    assert eff.axis("r").g2_si == pytest.approx(truth["G2_si"], rel=0.20)
    assert eff.fw_params()["ctrlINDI.g2"] == pytest.approx(truth["ctrlINDI.g2"], rel=0.20)


def test_thrust_map(flight):
    _, truth, _, _, thr = flight
    assert thr.k_cmd == pytest.approx(truth["K_cmd"], rel=0.03)


def test_pid_flown_log_gives_the_same_parameters(tmp_path):
    """The thesis' first estimates came from PID flights: the mixer is shared, so the
    effectiveness per motor unit must come out the same from a firmware-PID-flown log."""
    v = load_vehicle("cf21")
    res, path = simulate_identification(v, tmp_path / "pid.csv", seed=5, controller="pid")
    assert res.overall_status.name == "COMPLETE" and np.max(res.pos[:, 2]) < -0.3
    log = read_log(path)
    assert "controller.cmd_roll" in log and "ctrlINDI.cmd_roll" not in log
    truth = truth_values(v)
    act = estimate_actuator(log)
    eff = estimate_effectiveness(log, tau=act.tau_fit)
    assert act.tau_fit == pytest.approx(truth["tau"], rel=0.03)
    for ax in "pqr":
        assert eff.axis(ax).g1 == pytest.approx(truth[f"ctrlINDI.g1_{ax}"], rel=0.05), ax
    assert eff.axis("r").g2_si == pytest.approx(truth["G2_si"], rel=0.20)
    assert estimate_thrust_map(log, tau=act.tau_fit).k_cmd == pytest.approx(truth["K_cmd"],
                                                                            rel=0.03)


def test_truth_values_match_plant_finite_differences():
    """g1/G2/K from truth_values() agree with the plant's own force/moment model."""
    v = _modified()
    tr = truth_values(v)
    x = hover_state(v, (0.0, 0.0, -1.0))
    w0 = v.hover_rotor_speed()
    k = v.motor_map.cmd_thrust_max / 65535.0
    dw = k / (2 * v.thrust_quad * w0)          # rotor speed per command unit (quadratic thrust)
    Iinv = np.linalg.inv(v.inertia_matrix)
    du = 50.0
    mixers = {"p": np.array([-0.5, -0.5, 0.5, 0.5]), "q": np.array([0.5, -0.5, -0.5, 0.5]),
              "r": np.array([1.0, -1.0, 1.0, -1.0])}
    for i, ax in enumerate("pqr"):
        w_plus = np.sqrt((v.thrust_quad * w0**2 + mixers[ax] * du * k) / v.thrust_quad)
        w_minus = np.sqrt((v.thrust_quad * w0**2 - mixers[ax] * du * k) / v.thrust_quad)
        _, m_plus = forces_moments(x, w_plus, params=v)
        _, m_minus = forces_moments(x, w_minus, params=v)
        g1 = (Iinv @ (m_plus - m_minus))[i] / (2 * du)
        assert g1 == pytest.approx(tr[f"ctrlINDI.g1_{ax}"], rel=1e-3), ax
    # G2: yaw acceleration from the spin-up reaction for a rotor acceleration pattern
    xs = x.copy()
    xs[13:17] = w0
    acc = derivatives(xs, w0 + 10.0 * mixers["r"], params=v)  # rotors accelerate (u - w)/tau
    rotor_acc = 10.0 / v.motor_tau                            # rad/s^2 per rotor
    g2 = acc[12] / (rotor_acc / dw)                           # per (command unit / s)
    assert g2 == pytest.approx(tr["G2_si"], rel=1e-2)
    _, m0 = forces_moments(x, np.full(4, w0), params=v)
    f_plus, _ = forces_moments(x, np.sqrt((v.thrust_quad * w0**2 + 100 * k) / v.thrust_quad)
                               * np.ones(4), params=v)
    f_0, _ = forces_moments(x, np.full(4, w0), params=v)
    assert -(f_plus[2] - f_0[2]) / v.mass / 100 == pytest.approx(tr["K_cmd"], rel=1e-6)


@pytest.fixture(scope="module")
def real_shaped_flight(tmp_path_factory):
    """The simulated identification flight cut down to a real log's shape: motor PWM and
    battery only (no command columns, no act_dyn parameter), dropped-record runs."""
    from cfindi.ident.synthlog import to_real_shape

    v = load_vehicle("cf21")
    _, path = simulate_identification(v, tmp_path_factory.mktemp("rsf") / "ident.csv", seed=12)
    return truth_values(v), to_real_shape(read_log(path), seed=3)


def test_real_shaped_simulator_log_with_default_options(real_shaped_flight):
    truth, log = real_shaped_flight
    assert not any(n.startswith(("ctrlINDI.", "controller.", "stabilizer.")) for n in log.names)
    act = estimate_actuator(log)               # steps in the thrust reconstructed from PWM
    assert act.tau_fit == pytest.approx(truth["tau"], rel=0.03)
    eff = estimate_effectiveness(log, tau=act.tau_fit)
    assert eff.gaps["n_gaps"] >= 1 and eff.inputs["pwm_columns"][0] == "motor.m1"
    for i, ax in enumerate("pqr"):
        assert eff.axis(ax).g1 == pytest.approx(truth[f"ctrlINDI.g1_{ax}"], rel=0.05)
    assert eff.axis("r").g2_si == pytest.approx(truth["G2_si"], rel=0.2)
    thr = estimate_thrust_map(log, tau=act.tau_fit)
    assert thr.k_cmd == pytest.approx(truth["K_cmd"], rel=0.03)
    assert thr.gaps["n_gaps"] == eff.gaps["n_gaps"]
