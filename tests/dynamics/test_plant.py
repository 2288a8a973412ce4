"""Plant equations: free fall, hover equilibrium, rigid-body invariants, drag, floor, batching."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.dynamics import plant
from cfindi.dynamics.rotations import euler_to_quat, quat_to_rotmat
from cfindi.dynamics.state import IQW, NDIST, NX, POS, QUAT, RATES, ROTORS, VEL, hover_state
from cfindi.params import load_vehicle


@pytest.fixture(scope="module", params=["thesis", "cf21"])
def p(request):
    return load_vehicle(request.param)


def test_free_fall_is_g(p):
    p = p.with_(drag_lin=(0, 0, 0), drag_rotor=(0, 0, 0))
    x = hover_state(p, position=(0, 0, -10))
    x[ROTORS] = 0.0
    dx = plant.derivatives(x, np.zeros(4), params=p)
    assert dx[VEL] == pytest.approx([0, 0, p.gravity], abs=1e-12)
    # integrated: z(t) = z0 + g t^2 / 2 exactly for RK4 (polynomial of degree 2)
    x1 = plant.step(x, np.zeros(4), 1.0, params=p, substeps=100)
    assert x1[2] == pytest.approx(-10 + 0.5 * p.gravity, rel=1e-12)
    assert plant.specific_force(x, np.zeros(4), params=p) == pytest.approx([0, 0, 0], abs=1e-12)


def test_hover_equilibrium(p):
    x = hover_state(p, yaw=0.7)
    dx = plant.derivatives(x, x[ROTORS], params=p)
    assert np.max(np.abs(dx)) < 1e-10
    # accelerometer reads -g along body z in hover
    assert plant.specific_force(x, x[ROTORS], params=p) == pytest.approx([0, 0, -p.gravity])


def test_torque_free_rotation_conserves_momentum_and_energy(p):
    p0 = p.with_(drag_lin=(0, 0, 0), drag_rotor=(0, 0, 0))
    x = hover_state(p0, position=(0, 0, -100))
    x[ROTORS] = 0.0
    x[QUAT] = euler_to_quat([0.3, -0.2, 1.0])
    x[RATES] = [3.0, -2.0, 5.0]  # tumbling about a non-principal axis
    I = p0.inertia_matrix
    R0 = quat_to_rotmat(x[QUAT])
    L0 = R0 @ I @ x[RATES]
    E0 = 0.5 * x[RATES] @ I @ x[RATES]
    for _ in range(1000):
        x = plant.step(x, np.zeros(4), 1e-3, params=p0)
    L1 = quat_to_rotmat(x[QUAT]) @ I @ x[RATES]
    E1 = 0.5 * x[RATES] @ I @ x[RATES]
    assert np.linalg.norm(L1 - L0) / np.linalg.norm(L0) < 1e-8
    assert abs(E1 - E0) / E0 < 1e-8


def test_actuator_step_reaches_63_percent_at_tau(p):
    x = hover_state(p, position=(0, 0, -100))
    x[ROTORS] = 0.0
    w_cmd = 0.5 * p.omega_max
    n = 200
    dt = p.motor_tau / n
    for _ in range(n):
        x = plant.step(x, np.full(4, w_cmd), dt, params=p)
    assert x[ROTORS] / w_cmd == pytest.approx(1 - np.exp(-1), rel=1e-9)
    assert 1 - np.exp(-1) == pytest.approx(0.632, abs=5e-4)


def test_command_is_clipped(p):
    x = hover_state(p)
    dx = plant.derivatives(x, np.full(4, 10 * p.omega_max), params=p)
    assert dx[ROTORS] == pytest.approx((p.omega_max - x[ROTORS]) / p.motor_tau)


def test_drag_opposes_air_relative_velocity(p):
    x = hover_state(p)
    x[VEL] = [2.0, -1.0, 0.5]
    a_still = plant.derivatives(x, x[ROTORS], params=p)[VEL]
    assert np.all(np.sign(a_still - [0, 0, 0]) == -np.sign(x[VEL]))
    # wind equal to the ground speed: no drag
    d = np.zeros(NDIST)
    d[7:10] = x[VEL]
    a_wind = plant.derivatives(x, x[ROTORS], params=p, dist=d)[VEL]
    assert a_wind == pytest.approx([0, 0, 0], abs=1e-12)


def test_extra_mass_and_external_force(p):
    x = hover_state(p)
    d = np.zeros(NDIST)
    d[6] = 0.005
    az = plant.derivatives(x, x[ROTORS], params=p, dist=d)[5]
    assert az == pytest.approx(p.gravity * 0.005 / (p.mass + 0.005))
    d = np.zeros(NDIST)
    d[0] = 0.01
    assert plant.derivatives(x, x[ROTORS], params=p, dist=d)[3] == pytest.approx(0.01 / p.mass)


def test_floor_contact_no_fall_through_no_bounce(p):
    x = hover_state(p, position=(0, 0, -0.2))
    x[ROTORS] = 0.0
    zs = []
    for _ in range(1000):
        x = plant.step(x, np.zeros(4), 1e-3, params=p)
        zs.append(x[2])
    zs = np.array(zs)
    assert np.all(np.isfinite(x))
    assert zs.max() <= 0.0 and x[2] == 0.0
    assert np.all(np.diff(zs[zs > -0.2]) >= 0.0)  # monotone: no bounce
    assert x[VEL] == pytest.approx([0, 0, 0]) and x[IQW] == pytest.approx(1.0)
    # and it takes off again with enough thrust
    u = np.full(4, p.omega_max)
    for _ in range(300):
        x = plant.step(x, u, 1e-3, params=p)
    assert x[2] < -0.01


def test_batch_equals_loop(p):
    rng = np.random.default_rng(0)
    xs = np.stack([hover_state(p, position=rng.normal(size=3) - [0, 0, 2]) for _ in range(6)])
    xs[:, QUAT] = euler_to_quat(rng.normal(scale=0.3, size=(6, 3)))
    xs[:, RATES] = rng.normal(size=(6, 3))
    us = p.hover_rotor_speed() * (1 + 0.1 * rng.normal(size=(6, 4)))
    d = np.zeros((6, NDIST))
    d[:, 7:10] = rng.normal(size=(6, 3))
    batch = plant.step(xs.reshape(2, 3, NX), us.reshape(2, 3, 4), 0.01, params=p,
                       dist=d.reshape(2, 3, NDIST), substeps=5).reshape(6, NX)
    for i in range(6):
        single = plant.step(xs[i], us[i], 0.01, params=p, dist=d[i], substeps=5)
        np.testing.assert_array_equal(batch[i], single)
    # per-vehicle parameter sets broadcast row-wise
    heavy = p.with_(mass=1.2 * p.mass)
    two = plant.derivatives(np.stack([xs[0], xs[0]]), np.stack([us[0], us[0]]), params=[p, heavy])
    np.testing.assert_array_equal(two[0], plant.derivatives(xs[0], us[0], params=p))
    np.testing.assert_array_equal(two[1], plant.derivatives(xs[0], us[0], params=heavy))


def test_parallel_kernel_matches_serial(p):
    n = 2048
    x = hover_state(p, batch=n)
    x[:, RATES] = np.linspace(-1, 1, n)[:, None]
    u = np.full((n, 4), 1.05 * p.hover_rotor_speed())
    par = plant.step(x, u, 0.002, params=p, substeps=2, parallel=True)
    ser = np.stack([plant.step(x[i], u[i], 0.002, params=p, substeps=2) for i in (0, n // 2, n - 1)])
    np.testing.assert_array_equal(par[[0, n // 2, n - 1]], ser)


def test_step_out_argument_in_place(p):
    x = hover_state(p, batch=40)
    x[:, 11] = np.linspace(-1, 1, 40)
    u = np.full((40, 4), p.hover_rotor_speed() * 1.01)
    ref = plant.step(x, u, 0.004, params=p, substeps=4)
    for par in (False, True):
        y = x.copy()
        res = plant.step(y, u, 0.004, params=p, substeps=4, out=y, parallel=par)
        assert np.shares_memory(res, y)
        np.testing.assert_array_equal(y, ref)
