"""Propulsion force/moment signs (eq 2.17/2.18 re-derived for the firmware numbering), static maps."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.dynamics import actuators as A
from cfindi.dynamics import plant
from cfindi.dynamics.state import RATES, hover_state
from cfindi.errors import ConfigError
from cfindi.params import load_vehicle


@pytest.fixture(scope="module")
def cf():
    return load_vehicle("cf21")


def test_moment_signs_follow_motor_layout(cf):
    x = hover_state(cf)
    w0 = np.full(4, cf.hover_rotor_speed())
    F, M = plant.forces_moments(x, w0, params=cf)
    assert F == pytest.approx([0, 0, -cf.mass * cf.gravity])
    assert M == pytest.approx([0, 0, 0], abs=1e-15)
    dw = 50.0
    # M1 front-right, M2 rear-right faster -> right side lifts -> negative roll
    _, M = plant.forces_moments(x, w0 + [dw, dw, 0, 0], params=cf)
    assert M[0] < 0 and abs(M[1]) < 1e-12
    # M1, M4 (front) faster -> nose up -> positive pitch
    _, M = plant.forces_moments(x, w0 + [dw, 0, 0, dw], params=cf)
    assert M[1] > 0 and abs(M[0]) < 1e-12
    # M1, M3 spin CCW from above: their drag reaction turns the body clockwise = +yaw (FRD)
    _, M = plant.forces_moments(x, w0 + [dw, 0, dw, 0], params=cf)
    assert M[2] > 0 and M[:2] == pytest.approx([0, 0], abs=1e-12)
    # spin-up of CCW rotors also gives +yaw (reaction to the motor torque), I_r * sum(dW)
    _, M = plant.forces_moments(x, w0, params=cf, rotor_accel=[1000.0, 0, 1000.0, 0])
    assert M[2] == pytest.approx(2 * cf.rotor_inertia * 1000.0)


def test_g1_finite_difference_matches_analytic(cf):
    x = hover_state(cf)
    w0 = np.full(4, cf.hover_rotor_speed())
    h = 1e-3
    J = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        Fp, Mp = plant.forces_moments(x, w0 + e, params=cf)
        Fm, Mm = plant.forces_moments(x, w0 - e, params=cf)
        J[:3, j] = (Mp - Mm) / (2 * h)
        J[3, j] = -(Fp[2] - Fm[2]) / (2 * h)  # thrust magnitude row
    dT = 2 * cf.thrust_quad * w0[0]
    dQ = 2 * cf.torque_quad * w0[0]
    lx, ly = cf.lever_x, cf.lever_y
    expect = np.array([[-ly * dT, -ly * dT, ly * dT, ly * dT],
                       [lx * dT, -lx * dT, -lx * dT, lx * dT],
                       [dQ, -dQ, dQ, -dQ],
                       [dT, dT, dT, dT]])
    assert J == pytest.approx(expect, rel=1e-6)


def test_gyroscopic_moment_is_minus_omega_cross_h(cf):
    x = hover_state(cf)
    x[RATES] = [1.0, -2.0, 0.5]
    w = np.array([1800.0, 1700.0, 1750.0, 1600.0])
    _, M = plant.forces_moments(x, w, params=cf)
    _, M0 = plant.forces_moments(x, w, params=cf.with_(rotor_gyro=False))
    h = cf.rotor_inertia * np.dot(cf.spin_z, w) * np.array([0, 0, 1.0])
    assert M - M0 == pytest.approx(-np.cross(x[RATES], h), rel=1e-12)


def test_cmd_map_matches_firmware_compensation(cf):
    c = np.array([0.0, 6999.0, 7000.0, 30000.0, 65535.0])
    f = A.cmd_to_thrust(c, cf)
    assert f[:2] == pytest.approx([0, 0])
    assert f[2:] == pytest.approx(c[2:] / 65535 * 0.12)
    # compensation through PWM at any battery voltage reproduces the same thrust
    for vbat in (3.3, 3.7, 4.2):
        pwm = A.battery_compensate(c, cf, vbat)
        assert A.pwm_to_thrust(pwm, cf, vbat) == pytest.approx(f, abs=1e-9)
        assert np.all(pwm <= 65535)
    # lower battery needs a larger PWM for the same thrust
    assert A.battery_compensate(30000, cf, 3.4) > A.battery_compensate(30000, cf, 4.1)


def test_round_trips_and_hover(cf):
    w = np.linspace(800, 2300, 7)  # above THRUST_MIN (760 rad/s)
    assert A.thrust_to_rotor_speed(A.rotor_speed_to_thrust(w, cf), cf) == pytest.approx(w)
    assert A.cmd_to_rotor_speed(A.rotor_speed_to_cmd(w, cf), cf) == pytest.approx(w)
    assert A.pwm_to_rotor_speed(A.rotor_speed_to_pwm(w, cf, 3.9), cf, 3.9) == pytest.approx(w)
    hover_cmd = A.rotor_speed_to_cmd(cf.hover_rotor_speed(), cf)
    assert hover_cmd == pytest.approx(cf.mass * cf.gravity / 4 / 0.12 * 65535)
    assert A.rotor_speed_to_torque(1000.0, cf) == pytest.approx(0.0069929 * A.rotor_speed_to_thrust(1000.0, cf), rel=1e-4)
    assert A.first_order_alpha(0.0625, 0.002) == pytest.approx(0.03149, abs=1e-5)


def test_thesis_model_has_no_motor_map():
    th = load_vehicle("thesis")
    with pytest.raises(ConfigError, match="no motor_map"):
        A.cmd_to_thrust(1000, th)
    assert A.thrust_to_rotor_speed(th.mass * th.gravity / 4, th) == pytest.approx(th.hover_rotor_speed())


def test_pwm_to_rotor_speed_kernel_equals_composition(cf):
    pwm = np.array([[0.0, 10000.0, 30000.0, 65535.0], [70000.0, -5.0, 42000.0, 1.0]])
    for vbat in (3.5, 4.1):
        expect = A.thrust_to_rotor_speed(A.pwm_to_thrust(pwm, cf, vbat), cf)
        assert A.pwm_to_rotor_speed(pwm, cf, vbat) == pytest.approx(expect, rel=1e-12)
