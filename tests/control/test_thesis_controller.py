"""Thesis-form INDI controller: equilibrium, signs, saturations, rates, batch == loop, gains file."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cfindi.control.base import (
    MODE_ATTITUDE, MODE_VELOCITY, Controller, pack_measurement, pack_reference,
)
from cfindi.control.gains import ThesisGains, gains_from_table, load_gains
from cfindi.control.indi_outer import N_OMEAS, OUT_PITCH, OUT_ROLL, OUT_THRUST, ThesisOuterLoop
from cfindi.control.thesis import ThesisINDI
from cfindi.errors import ConfigError
from cfindi.params.vehicle import load_vehicle


@pytest.fixture(scope="module")
def veh():
    return load_vehicle("cf21")


def _hover_meas(veh, pos=(0.0, 0.0, -1.0), gyro=(0.0, 0.0, 0.0), quat=(0, 0, 0, 1.0), rotor=None):
    return pack_measurement(np.array(pos), np.zeros(3), np.array(quat, float), np.array(gyro),
                            np.array([0.0, 0.0, -veh.gravity]), rotor)


def _att_ref(roll=0.0, pitch=0.0, yaw=0.0, thrust=None, veh=None):
    return pack_reference(pos=np.array([0.0, 0.0, -1.0]), roll=roll, pitch=pitch, yaw=yaw,
                          thrust=veh.mass * veh.gravity if thrust is None else thrust,
                          mode=MODE_ATTITUDE)


def test_protocol_and_hover_equilibrium(veh) -> None:
    c = ThesisINDI(veh)
    assert isinstance(c, Controller)
    s = c.init()
    m = _hover_meas(veh)
    r = pack_reference(pos=np.array([0.0, 0.0, -1.0]))
    for _ in range(50):
        s, u = c.step(s, m, r)
    np.testing.assert_allclose(u, veh.hover_rotor_speed(), rtol=1e-9)
    lg = c.log(s)
    assert lg["thrust_cmd"] == pytest.approx(veh.mass * veh.gravity, rel=1e-9)
    assert abs(lg["roll_cmd"]) < 1e-12 and abs(lg["pitch_cmd"]) < 1e-12


def test_step_is_pure(veh) -> None:
    c = ThesisINDI(veh)
    s = c.init()
    s0 = s.copy()
    c.step(s, _hover_meas(veh, gyro=(0.3, 0, 0)), _att_ref(veh=veh))
    np.testing.assert_array_equal(s, s0)


@pytest.mark.parametrize("axis,sign_pattern", [
    (0, (-1, -1, +1, +1)),  # + roll (right wing down): left rotors M3, M4 speed up
    (1, (+1, -1, -1, +1)),  # + pitch (nose up): front rotors M1, M4 speed up
    (2, (+1, -1, +1, -1)),  # + yaw (nose right, clockwise from above): CCW rotors M1, M3
])
def test_positive_attitude_command_signs(veh, axis: int, sign_pattern) -> None:
    c = ThesisINDI(veh)
    s = c.init()
    ang = [0.0, 0.0, 0.0]
    ang[axis] = 0.1
    s, u = c.step(s, _hover_meas(veh), _att_ref(*ang, veh=veh))
    du = u - veh.hover_rotor_speed()
    assert np.all(np.sign(du) == np.array(sign_pattern)), du
    assert abs(du.sum()) < 1e-6 * veh.hover_rotor_speed() * 4  # collective unchanged (linearised)
    assert c.log(s)[f"rate_ref_{'pqr'[axis]}"] == pytest.approx(4.0 * 0.1)


def test_positive_rate_disturbance_is_opposed(veh) -> None:
    c = ThesisINDI(veh)
    s = c.init()
    s, u = c.step(s, _hover_meas(veh, gyro=(0.5, 0.0, 0.0)), _att_ref(veh=veh))
    du = u - veh.hover_rotor_speed()
    assert du[0] > 0 and du[1] > 0 and du[2] < 0 and du[3] < 0  # roll left
    assert c.log(s)["nu_p"] == pytest.approx(-10.0 * 0.5)


@pytest.mark.parametrize("err,expect", [((1.0, 0, 0), ("pitch", -1)), ((0, 1.0, 0), ("roll", +1)),
                                        ((0, 0, 1.0), ("thrust", -1))])
def test_outer_loop_signs(veh, err, expect) -> None:
    c = ThesisINDI(veh)
    s = c.init()
    ref = pack_reference(pos=np.array([0.0, 0.0, -1.0]) + np.array(err))
    s, _ = c.step(s, _hover_meas(veh), ref)
    lg = c.log(s)
    name, sign = expect
    if name == "thrust":
        assert np.sign(lg["thrust_cmd"] - veh.mass * veh.gravity) == sign  # go down: less thrust
    else:
        assert np.sign(lg[f"{name}_cmd"]) == sign  # north: nose down; east: right wing down


def test_saturations(veh) -> None:
    g = load_gains("thesis").with_(max_tilt=math.radians(10.0), max_rate=math.radians(200.0))
    c = ThesisINDI(veh, g)
    s = c.init()
    far = pack_reference(pos=np.array([100.0, -100.0, -1.0]))
    for _ in range(20):
        s, u = c.step(s, _hover_meas(veh), far)
    lg = c.log(s)
    assert lg["vel_ref_x"] == pytest.approx(g.max_vel[0]) and lg["vel_ref_y"] == pytest.approx(-g.max_vel[1])
    assert lg["roll_cmd"] == pytest.approx(-g.max_tilt) and lg["pitch_cmd"] == pytest.approx(-g.max_tilt)
    # thrust clamp: frozen "no climb" measurement with a far-up reference winds T_c up to the limit
    up = pack_reference(pos=np.array([0.0, 0.0, -100.0]))
    s = c.init()
    for _ in range(3000):
        s, u = c.step(s, _hover_meas(veh), up)
    lg = c.log(s)
    assert lg["vel_ref_z"] == pytest.approx(-g.max_vel[2])
    assert lg["thrust_cmd"] == pytest.approx(g.thrust_max_frac * veh.max_thrust())
    assert np.all(u <= veh.omega_max) and np.all(u >= veh.omega_min)
    # rate and angular acceleration clamps
    s = c.init()
    s, u = c.step(s, _hover_meas(veh, gyro=(50.0, 0, 0)), _att_ref(roll=1.5, pitch=-1.5, veh=veh))
    lg = c.log(s)
    assert lg["rate_ref_p"] == pytest.approx(g.max_rate)  # K_η·1.5 = 6 rad/s > 3.49
    assert lg["rate_ref_q"] == pytest.approx(-g.max_rate)
    assert lg["nu_p"] == pytest.approx(-g.max_ang_acc)


def test_yaw_error_is_wrapped(veh) -> None:
    c = ThesisINDI(veh)
    s = c.init()
    q = (0.0, 0.0, math.sin(-3.0 / 2), math.cos(-3.0 / 2))  # ψ = −3.0 rad
    s, _ = c.step(s, _hover_meas(veh, quat=q), _att_ref(yaw=3.0, veh=veh))
    # shortest way from −3.0 to +3.0 is −0.283 rad (turn left), not +6.0
    assert c.log(s)["rate_ref_r"] == pytest.approx(4.0 * (6.0 - 2 * math.pi), rel=1e-9)


def test_measured_rotor_speed_feedback(veh) -> None:
    g = load_gains("thesis").with_(rotor_feedback="measured")
    c = ThesisINDI(veh, g)
    s = c.init()
    w = np.full(4, veh.hover_rotor_speed() * 1.05)
    s, _ = c.step(s, _hover_meas(veh, rotor=w), _att_ref(veh=veh))
    om_f = c.log(s)["omega_f_m1"]
    assert om_f > veh.hover_rotor_speed()  # the measurement enters H(z)
    c2 = ThesisINDI(veh)  # model feedback ignores the measurement
    s2, _ = c2.step(c2.init(), _hover_meas(veh, rotor=w), _att_ref(veh=veh))
    assert c2.log(s2)["omega_f_m1"] == pytest.approx(veh.hover_rotor_speed(), rel=1e-12)


def test_outer_rate_decimation_holds_commands(veh) -> None:
    c = ThesisINDI(veh, load_gains("thesis").with_(outer_rate_hz=100.0))
    assert c.decimation == 5
    s = c.init()
    ref = pack_reference(pos=np.array([1.0, 0.0, -1.0]))
    cmds = []
    for k in range(10):
        m = _hover_meas(veh)
        m[3] = 0.05 * k  # a changing velocity measurement
        s, _ = c.step(s, m, ref)
        cmds.append(float(c.log(s)["pitch_cmd"]))
    assert len(set(cmds[0:5])) == 1 and len(set(cmds[5:10])) == 1 and cmds[0] != cmds[5]


def test_batch_equals_loop(veh) -> None:
    c = ThesisINDI(veh)
    rng = np.random.default_rng(7)
    n = 6
    S = c.init((2, 3))
    meas = np.stack([_hover_meas(veh, pos=rng.normal(size=3), gyro=rng.normal(size=3) * 0.2)
                     for _ in range(n)]).reshape(2, 3, -1)
    ref = pack_reference(pos=rng.normal(size=(2, 3, 3)), yaw=rng.normal(size=(2, 3)))
    ref[0, 1, 13] = MODE_ATTITUDE
    ref[1, 2, 13] = MODE_VELOCITY
    Sb, Ub = S, None
    for _ in range(7):
        Sb, Ub = c.step(Sb, meas, ref)
    for i in range(2):
        for j in range(3):
            s1 = c.init()
            for _ in range(7):
                s1, u1 = c.step(s1, meas[i, j], ref[i, j])
            np.testing.assert_array_equal(Sb[i, j], s1)
            np.testing.assert_array_equal(Ub[i, j], u1)


def test_standalone_outer_loop_matches_embedded(veh) -> None:
    g = load_gains("thesis").with_(outer_rate_hz=100.0)
    outer = ThesisOuterLoop(g, veh.mass, veh.max_thrust(), veh.motor_tau)
    so = outer.init()
    m = np.zeros(N_OMEAS)
    m[0:3] = (0.0, 0.0, -1.0)
    ref = pack_reference(pos=np.array([0.5, -0.2, -1.3]), yaw=0.4)
    so, out = outer.step(so, m, ref)
    c = ThesisINDI(veh, g)
    s, _ = c.step(c.init(), _hover_meas(veh), ref)
    lg = c.log(s)
    assert out[OUT_ROLL] == pytest.approx(lg["roll_cmd"], abs=1e-12)
    assert out[OUT_PITCH] == pytest.approx(lg["pitch_cmd"], abs=1e-12)
    assert out[OUT_THRUST] == pytest.approx(lg["thrust_cmd"], abs=1e-12)
    assert out[2] == pytest.approx(0.4)
    # hardware variant: at rest with zero error the commanded thrust stays at m g
    so = outer.init((4,))
    mm = np.broadcast_to(m, (4, N_OMEAS)).copy()
    for _ in range(100):
        so, out = outer.step(so, mm, pack_reference(pos=np.array([0.0, 0.0, -1.0])))
    np.testing.assert_allclose(out[:, OUT_THRUST], veh.mass * veh.gravity, rtol=1e-12)


def test_gains_file_and_validation() -> None:
    g = load_gains("thesis")
    assert g.k_eta == (4.0, 4.0, 4.0) and g.k_xi == (0.7, 0.7, 0.7)
    assert g.max_tilt == pytest.approx(math.radians(30.0))
    assert all(g.sources.get(k) for k in ("k_eta", "filter_wn", "max_tilt"))
    fw = load_gains("firmware_like")
    assert fw.k_omega == (24.0, 24.0, 24.0) and fw.max_tilt == pytest.approx(math.radians(10.0))
    with pytest.raises(ConfigError):
        load_gains("nope")
    with pytest.raises(ConfigError):
        ThesisGains(outer_rate_hz=300.0)  # does not divide 500 Hz
    with pytest.raises(ConfigError):
        ThesisGains(k_eta=(1.0, float("nan"), 1.0))
    with pytest.raises(ConfigError):
        ThesisGains(rotor_feedback="psychic")
    with pytest.raises(ConfigError):
        gains_from_table("x", {"k_eta": {"value": [1, 2, 3]}})  # no source
    with pytest.raises(ConfigError):
        gains_from_table("x", {"bogus": {"value": 1, "source": "s"}})


@pytest.mark.parametrize("vname", ["thesis", "cf21"])
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_positive_command_accelerates_the_plant_positively(vname: str, axis: int) -> None:
    """+roll command -> the plant's ṗ > 0 (right wing down), +pitch -> q̇ > 0, +yaw -> ṙ > 0.

    Rotor inertia off (G2 = 0), so that holding the rotors at the command reproduces exactly
    what the inversion assumed; the products of inertia must then be fully decoupled by I⁻¹.
    """
    from cfindi.dynamics import plant
    from cfindi.dynamics.state import hover_state

    veh = load_vehicle(vname).with_(rotor_gyro=False)
    c = ThesisINDI(veh)
    s = c.init()
    ang = [0.0, 0.0, 0.0]
    ang[axis] = 0.2
    s, u = c.step(s, _hover_meas(veh), _att_ref(*ang, veh=veh))
    x = hover_state(veh, (0.0, 0.0, -1.0))
    x[13:17] = u  # as if the rotors had reached the command
    dx = plant.derivatives(x, u, params=veh)
    rate_dot = dx[10:13]
    assert rate_dot[axis] > 0
    others = [i for i in range(3) if i != axis]
    assert np.all(np.abs(rate_dot[others]) < 0.02 * abs(rate_dot[axis]))
    # INDI inverts the model: the achieved angular acceleration equals the virtual input ν
    nu = c.log(s)[f"nu_{'pqr'[axis]}"]
    rel = 1e-9 if veh.thrust_quad == 0.0 else 0.02  # quadratic rotors: 2nd-order error only
    assert rate_dot[axis] == pytest.approx(nu, rel=rel)


def test_outer_loop_velocity_mode_and_rotor_thrust_feedback(veh) -> None:
    g = load_gains("thesis").with_(outer_thrust_feedback="rotor")
    outer = ThesisOuterLoop(g, veh.mass, veh.max_thrust(), veh.motor_tau)
    m = np.zeros(N_OMEAS)
    ref = pack_reference(pos=np.array([50.0, 0.0, 0.0]), vel=np.array([0.4, 0.0, 0.0]),
                         mode=MODE_VELOCITY)
    so, out = outer.step(outer.init(), m, ref, thrust0=0.25)
    lg_vref = so[..., 33]  # SO_VREF: velocity mode ignores the position reference
    assert lg_vref == pytest.approx(0.4)
    assert out[7] == pytest.approx(0.25)  # T0 is the supplied (rotor-speed based) thrust
    assert out[OUT_THRUST] == pytest.approx(0.25 + out[6])
