"""G1, G2 (eqs 2.21-2.22) and the outer G (eq 2.32) against finite differences of the plant."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.control.indi_inner import g1g2
from cfindi.control.indi_outer import outer_G
from cfindi.dynamics.plant import forces_moments
from cfindi.dynamics.state import NX
from cfindi.params.vehicle import load_vehicle

TS = 1.0 / 500.0


def _state(rates=(0.0, 0.0, 0.0), quat=(0.0, 0.0, 0.0, 1.0)) -> np.ndarray:
    x = np.zeros(NX)
    x[6:10] = quat
    x[10:13] = rates
    return x


def _ang_acc_and_thrust(veh, x, w, wdot=None) -> np.ndarray:
    f, m = forces_moments(x, w, params=veh, rotor_accel=wdot)
    return np.r_[np.linalg.solve(veh.inertia_matrix, m), -f[2]]


@pytest.mark.parametrize("vname", ["thesis", "cf21"])
@pytest.mark.parametrize("rates", [(0.0, 0.0, 0.0), (2.0, -3.0, 1.5)])
@pytest.mark.parametrize("gyro", [True, False])
def test_g1_matches_finite_difference_of_plant(vname: str, rates, gyro: bool) -> None:
    veh = load_vehicle(vname).with_(rotor_gyro=gyro)
    w0 = veh.hover_rotor_speed() * np.array([1.0, 1.1, 0.9, 1.05])
    x = _state(rates)
    G1, _ = g1g2(veh, w0, np.array(rates), TS)
    h = 1e-3 * veh.hover_rotor_speed()
    J = np.empty((4, 4))
    for j in range(4):
        dw = np.zeros(4)
        dw[j] = h
        J[:, j] = (_ang_acc_and_thrust(veh, x, w0 + dw) - _ang_acc_and_thrust(veh, x, w0 - dw)) / (2 * h)
    np.testing.assert_allclose(G1, J, rtol=1e-6, atol=1e-9 * np.abs(J).max())
    assert np.linalg.matrix_rank(G1) == 4  # invertible: 4 rotors control 3 moments + thrust


@pytest.mark.parametrize("vname", ["thesis", "cf21"])
def test_g2_is_the_spin_up_torque_per_step(vname: str) -> None:
    veh = load_vehicle(vname)
    w0 = np.full(4, veh.hover_rotor_speed())
    x = _state()
    _, G2 = g1g2(veh, w0, None, TS)
    # plant: angular acceleration from a rotor acceleration Ω̇; G2 maps ΔΩ per step (ΔΩ = Ω̇ Ts)
    J = np.empty((4, 4))
    for j in range(4):
        wd = np.zeros(4)
        wd[j] = 1.0
        J[:, j] = (_ang_acc_and_thrust(veh, x, w0, wd) - _ang_acc_and_thrust(veh, x, w0)) / TS
    J[3] = 0.0
    np.testing.assert_allclose(G2, J, rtol=1e-9, atol=1e-15)
    assert np.all(G2[3] == 0.0)
    # physics: spinning up the CCW rotors M1/M3 yaws the body clockwise (+r), the same sign as
    # their drag reaction torque (G1 yaw row); the thesis' "M_P = M_C - M_gyro" has it opposite
    G1, _ = g1g2(veh, w0, None, TS)
    assert np.all(np.sign(G2[2]) == np.sign(G1[2]))
    assert G2[2, 0] > 0 and G2[2, 2] > 0 and G2[2, 1] < 0 and G2[2, 3] < 0


def test_g1_signs_match_firmware_motor_layout() -> None:
    veh = load_vehicle("cf21")
    G1, _ = g1g2(veh, np.full(4, veh.hover_rotor_speed()), None, TS)
    # roll (+ = right wing down): left rotors M3, M4 roll right; pitch (+ nose up): front M1, M4
    assert G1[0, 0] < 0 and G1[0, 1] < 0 and G1[0, 2] > 0 and G1[0, 3] > 0
    assert G1[1, 0] > 0 and G1[1, 1] < 0 and G1[1, 2] < 0 and G1[1, 3] > 0
    assert G1[2, 0] > 0 and G1[2, 1] < 0 and G1[2, 2] > 0 and G1[2, 3] < 0  # M1/M3 CCW
    assert np.all(G1[3] > 0)


def _acc_world(veh, phi, theta, psi, T) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    q = Rotation.from_euler("ZYX", [psi, theta, phi]).as_quat()
    x = _state(quat=q)
    w = np.full(4, float(np.sqrt(T / 4 / veh.thrust_quad)))
    f, _ = forces_moments(x, w, params=veh)
    return Rotation.from_quat(q).apply(f) / veh.mass + np.array([0.0, 0.0, veh.gravity])


@pytest.mark.parametrize("att", [(0.0, 0.0, 0.0), (0.2, -0.1, 0.7), (-0.3, 0.25, -2.5)])
def test_outer_G_matches_finite_difference_of_plant(att) -> None:
    veh = load_vehicle("cf21")
    phi, theta, psi = att
    T = veh.mass * veh.gravity * 1.1
    G = outer_G(np.array(phi), np.array(theta), np.array(psi), np.array(T), veh.mass)
    J = np.empty((3, 3))
    for k, h in enumerate((1e-6, 1e-6, 1e-7)):
        up = [phi, theta, T]
        dn = [phi, theta, T]
        up[k] += h
        dn[k] -= h
        J[:, k] = (_acc_world(veh, up[0], up[1], psi, up[2])
                   - _acc_world(veh, dn[0], dn[1], psi, dn[2])) / (2 * h)
    np.testing.assert_allclose(G, J, rtol=1e-6, atol=1e-6)


def test_thesis_eq_2_32_as_printed_is_minus_the_jacobian() -> None:
    phi, theta, psi, T = 0.2, -0.1, 0.7, 0.3
    c, s = np.cos, np.sin
    printed = np.array([
        [(-c(psi) * s(theta) * s(phi) + s(psi) * c(phi)) * T, c(psi) * c(theta) * c(phi) * T,
         c(psi) * s(theta) * c(phi) + s(psi) * s(phi)],
        [(-s(psi) * s(theta) * s(phi) - c(psi) * c(phi)) * T, s(psi) * c(theta) * c(phi) * T,
         s(psi) * s(theta) * c(phi) - c(psi) * s(phi)],
        [-c(theta) * s(phi) * T, -s(theta) * c(phi) * T, c(theta) * c(phi)]])
    np.testing.assert_allclose(outer_G(phi, theta, psi, T, 1.0), -printed, atol=1e-14)


def _fw_outer_R_G(phi: float, theta: float, psi: float) -> tuple[np.ndarray, np.ndarray]:
    """The firmware-form outer loop's own rotation M_OB and effectiveness G (3x3, columns
    d/dphi, d/dtheta, d/d(-T/m)), from one call of its kernel at steady filtered angles."""
    from cfindi.fw import names as fwn
    from cfindi.fw.indi import FirmwareINDI
    from cfindi.fw.indi_kernel import _outer, fw_preload_in_flight_kernel
    from cfindi.fw.indi_layout import FI_ACC, FI_ATT, FS_WK, N_FI, N_FSP

    ctrl = FirmwareINDI()
    st = ctrl.init()
    inp = np.zeros(N_FI)
    inp[FI_ATT:FI_ATT + 3] = np.degrees([phi, theta, -psi])  # fw: yaw + CCW (ENU)
    inp[FI_ACC + 2] = 1.0
    fw_preload_in_flight_kernel(st, inp)  # filter histories at steady state: filtered = input
    _outer(st, ctrl._prm(), inp, np.zeros(N_FSP))
    assert fwn.GRAVITY_FW == pytest.approx(9.81)
    return st[FS_WK:FS_WK + 9].reshape(3, 3).copy(), st[FS_WK + 9:FS_WK + 18].reshape(3, 3).copy()


@pytest.mark.parametrize("angles", [(0.1, 0.05, -0.4), (-0.3, 0.2, 2.5), (0.0, 0.0, 0.0)])
def test_firmware_outer_G_matches_finite_differences_of_the_firmware_form_code(angles) -> None:
    """The firmware's G (position_controller_indi.c, angle columns with g for T/m) against
    central differences of the specific force its own code models, a = M_OB(phi, theta, psi)
    [0, 0, u] with u = -T/m = -g at hover; and ours equals it (thrust column scaled by -m)."""
    phi, theta, psi = angles
    g, h, m = 9.81, 1e-6, 0.029
    R0, Gfw = _fw_outer_R_G(phi, theta, psi)

    def acc(ph: float, th: float, u: float) -> np.ndarray:
        return _fw_outer_R_G(ph, th, psi)[0] @ np.array([0.0, 0.0, u])

    fd = np.column_stack([(acc(phi + h, theta, -g) - acc(phi - h, theta, -g)) / (2 * h),
                          (acc(phi, theta + h, -g) - acc(phi, theta - h, -g)) / (2 * h),
                          (acc(phi, theta, -g + h) - acc(phi, theta, -g - h)) / (2 * h)])
    np.testing.assert_allclose(Gfw, fd, atol=1e-6)
    # ours, with T = m g: the same matrix once the thrust column is scaled to the input -T/m
    G = outer_G(phi, theta, psi, m * g, m)
    G[:, 2] *= -m
    np.testing.assert_allclose(G, Gfw, atol=1e-9)
