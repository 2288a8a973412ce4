"""INDI reduces the attitude dynamics to the actuator lag (Smeur 2016): with synchronised H(z)
on ω̇ and on the actuator model, the nonlinear plant's roll step under the thesis inner loop
matches the linear model  φ̈ = a,  τ ȧ = ν_zoh − a,  ν = K_ω(K_η(φ_ref − φ) − p)."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.control.base import MODE_ATTITUDE, pack_measurement, pack_reference
from cfindi.control.gains import load_gains
from cfindi.control.thesis import ThesisINDI
from cfindi.dynamics import plant
from cfindi.dynamics.state import hover_state
from cfindi.params.vehicle import load_vehicle


def _linear_model(k_eta: float, k_om: float, tau: float, step: float, n: int) -> np.ndarray:
    dt, phi, p, a, nu = 1e-3, 0.0, 0.0, 0.0, 0.0
    out = np.empty(n)
    for k in range(n):
        if k % 2 == 0:
            nu = k_om * (k_eta * (step - phi) - p)
        e = np.exp(-dt / tau)  # exact first-order lag over the ZOH interval
        a_new = nu + (a - nu) * e
        p += dt * 0.5 * (a + a_new)
        phi += dt * p
        a = a_new
        out[k] = phi
    return out


@pytest.mark.parametrize("vname,gyro", [("thesis", False), ("cf21", True)])
def test_roll_step_matches_actuator_limited_linear_model(vname: str, gyro: bool) -> None:
    veh = load_vehicle(vname).with_(rotor_gyro=gyro)
    g = load_gains("thesis")
    c = ThesisINDI(veh, g)
    x = hover_state(veh, (0.0, 0.0, -1.0))
    s = c.init()
    step = np.radians(10.0)
    ref = pack_reference(pos=np.array([0.0, 0.0, -1.0]), roll=step, thrust=veh.mass * veh.gravity,
                         mode=MODE_ATTITUDE)
    n = 1500
    w = np.full(4, veh.hover_rotor_speed())
    sf = plant.specific_force(x, w, params=veh)
    phi = np.empty(n)
    for k in range(n):
        if k % 2 == 0:
            m = pack_measurement(x[0:3], x[3:6], x[6:10], x[10:13], sf)
            s, w = c.step(s, m, ref)
        x = plant.step(x, w, 1e-3, params=veh)
        sf = plant.specific_force(x, w, params=veh)
        qx, qw = x[6], x[9]
        phi[k] = 2.0 * np.arctan2(qx, qw)  # pure roll (other axes stay ~0)
    lin = _linear_model(g.k_eta[0], g.k_omega[0], veh.motor_tau, step, n)
    # measured: 0.13 % of the step for both vehicles (model error, products of inertia, 2nd order)
    assert np.max(np.abs(phi - lin)) < 0.01 * step
    assert abs(phi[-1] - step) < 0.02 * step
