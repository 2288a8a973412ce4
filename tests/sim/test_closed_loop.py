"""Closed-loop behaviour with the thesis INDI (physical assertions), batching, exit statuses."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.control.base import OUTPUT_ROTOR_SPEED
from cfindi.dynamics.sensors import SensorConfig
from cfindi.dynamics.state import hover_state
from cfindi.params import load_vehicle
from cfindi.sim import ExitStatus, hold_reference, simulate
from cfindi.sim.metrics import step_metrics
from cfindi.sim.report import disturbance_metrics
from cfindi.sim.scenarios import make_controller, run_scenario, step_reference


@pytest.fixture(scope="module", params=["thesis", "cf21"])
def vehicle(request):
    return load_vehicle(request.param)


def test_hover_holds_position_with_noise(vehicle):
    ctrl = make_controller("thesis", vehicle)
    res = simulate(ctrl, vehicle, duration=5.0, reference=hold_reference([0.5, -0.5, -1.0]),
                   x0=hover_state(vehicle, (0.5, -0.5, -1.0)), sensors=SensorConfig.crazyflie(),
                   seed=3)
    assert res.overall_status == ExitStatus.COMPLETE
    err = np.linalg.norm(res.pos - res.ref_pos, axis=-1)
    assert err.max() < 0.03          # metres, noisy flow-deck-like estimates
    assert np.degrees(res.tilt).max() < 2.0


def test_one_metre_step_settles_without_overshoot(vehicle):
    ctrl = make_controller("thesis", vehicle)
    res = simulate(ctrl, vehicle, duration=9.0, reference=step_reference(((1.0, 1.0),)),
                   x0=hover_state(vehicle, (0, 0, -1.0)), sensors=SensorConfig.crazyflie(), seed=1)
    assert res.overall_status == ExitStatus.COMPLETE
    m = step_metrics(res.t, res.pos[:, 0], 1.0, 0.0, 1.0)
    assert m["overshoot_pct"] <= 5.0
    assert m["settling_time_2pct_s"] is not None and m["settling_time_2pct_s"] < 6.0
    assert m["steady_state_error"] < 0.01
    assert abs(res.pos[-1, 2] + 1.0) < 0.02  # altitude held during the manoeuvre


def test_outer_loop_at_100_hz_still_tracks():
    v = load_vehicle("thesis")
    ctrl = make_controller("thesis", v, outer_rate_hz=100.0)
    res = simulate(ctrl, v, duration=8.0, reference=step_reference(((1.0, 1.0),)),
                   x0=hover_state(v, (0, 0, -1.0)))
    m = step_metrics(res.t, res.pos[:, 0], 1.0, 0.0, 1.0)
    assert res.overall_status == ExitStatus.COMPLETE and m["overshoot_pct"] <= 5.0
    assert m["steady_state_error"] < 0.01


def test_five_gram_disturbance_rejected(vehicle):
    run = run_scenario("disturbance", vehicle, duration=9.0, seed=2)
    d = disturbance_metrics(run)
    assert run.result.overall_status == ExitStatus.COMPLETE
    # vertical acceleration back on its reference (within 10 % of m_r g / m) within ~0.5 s
    assert d["acc_recovery_attach_s"] is not None and d["acc_recovery_attach_s"] < 0.5
    assert d["acc_recovery_remove_s"] is not None and d["acc_recovery_remove_s"] < 0.5
    # the attached mass first accelerates the vehicle downwards by about m_r g / (m + m_r)
    res = run.result
    i = np.searchsorted(res.t, 2.0) + 1
    expect = 0.005 * vehicle.gravity / (vehicle.mass + 0.005)
    assert res.acc[i, 2] == pytest.approx(expect, rel=0.1)
    assert d["max_altitude_deviation_m"] < 0.15


def test_gyro_effect_is_small():
    run = run_scenario("gyro", load_vehicle("thesis"), duration=7.0, sensors=SensorConfig.ideal())
    assert run.facts["max_position_difference_m"] < 0.01  # thesis Fig 3-4: "almost the same"
    assert run.facts["max_position_difference_m"] > 0.0   # but the effect is modelled


def test_batch_equals_loop_of_single_runs():
    v = load_vehicle("cf21")
    plist = [v, v.with_(mass=v.mass * 1.1), v.with_(thrust_quad=v.thrust_quad * 0.9)]
    ctrl = make_controller("thesis", v)
    ref = step_reference(((0.5, 0.3),))
    x0 = np.stack([hover_state(p, (0, 0, -1.0)) for p in plist])
    batch = simulate(ctrl, plist, duration=1.5, reference=ref, x0=x0)
    for i, p in enumerate(plist):
        single = simulate(make_controller("thesis", v), p, duration=1.5, reference=ref, x0=x0[i])
        np.testing.assert_array_equal(batch.x[:, i], single.x)
        np.testing.assert_array_equal(batch.u[:, i], single.u)


class _ConstantRotors:
    """Test double: open-loop constant rotor-speed command (exercises the simulator only)."""

    name = "constant"
    output = OUTPUT_ROTOR_SPEED
    rate_hz = 500.0
    n_state = 1

    def __init__(self, w):
        self.w = np.asarray(w, float)

    def init(self, batch_shape=()):
        return np.zeros((*batch_shape, 1))

    def step_inplace(self, state, meas, ref, u_out):
        u_out[...] = self.w

    def log(self, state):
        return {}


def test_exit_statuses():
    v = load_vehicle("cf21")
    wh = v.hover_rotor_speed()
    ok = simulate(_ConstantRotors(np.full(4, wh)), v, duration=0.5)
    assert ok.overall_status == ExitStatus.COMPLETE and ok.pos[-1] == pytest.approx([0, 0, -1])
    fall = simulate(_ConstantRotors(np.zeros(4)), v, duration=2.0)
    assert fall.overall_status == ExitStatus.CRASHED
    assert float(fall.status_time) == pytest.approx(np.sqrt(2 / v.gravity), abs=0.05)
    spin = simulate(_ConstantRotors([wh * 1.3, wh * 0.7, wh * 1.3, wh * 0.7]), v, duration=5.0,
                    x0=hover_state(v, (0, 0, -50)))
    assert spin.overall_status == ExitStatus.DIVERGED
    nan = simulate(_ConstantRotors(np.full(4, np.nan)), v, duration=0.5)
    assert nan.overall_status == ExitStatus.NAN
    # a batch reports the worst vehicle, and each vehicle on its own
    mixed = simulate(_ConstantRotors(np.full(4, wh)), [v, v.with_(mass=v.mass * 2)], duration=2.0)
    assert mixed.status.tolist() == [ExitStatus.COMPLETE, ExitStatus.CRASHED]


def test_hover_in_wind_leans_into_it():
    v = load_vehicle("cf21")
    run = run_scenario("hover", v, duration=6.0, sensors=SensorConfig.ideal(), wind=(2.0, 0.0, 0.0))
    res = run.result
    assert res.overall_status == ExitStatus.COMPLETE
    late = res.t > 4.0
    assert np.abs(res.pos[late] - res.ref_pos[late]).max() < 0.02   # INDI rejects the drag
    # drag pushes north: the vehicle pitches nose-up to point thrust south, by atan(F_drag / W)
    w_sum = res.rotor[late].sum(axis=-1).mean()
    f_drag = v.drag_rotor[0] * w_sum * 2.0
    expect = np.arctan(f_drag / (v.mass * v.gravity))
    assert res.euler[late, 1].mean() == pytest.approx(expect, rel=0.1)
