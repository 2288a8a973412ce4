"""Boundary conversions: round trips and known values for every function in cfindi.frames."""
from __future__ import annotations

import numpy as np
import pytest
from cflib.utils.encoding import compress_quaternion, decompress_quaternion

from cfindi import frames as F
from cfindi.dynamics.rotations import euler_to_quat, quat_to_euler, quat_to_rotmat

RNG = np.random.default_rng(42)


def _rand_quat(n):
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_angles():
    assert F.deg2rad(180.0) == pytest.approx(np.pi)
    assert F.rad2deg(np.pi / 2) == pytest.approx(90.0)
    a = RNG.uniform(-10, 10, 50)
    assert F.rad2deg(F.deg2rad(a)) == pytest.approx(a)
    assert F.wrap_pi(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
    assert F.wrap_180(190.0) == pytest.approx(-170.0)
    assert np.all(np.abs(F.wrap_pi(a)) <= np.pi)


def test_vectors_known_and_round_trip():
    assert F.enu_to_ned([1.0, 2.0, 3.0]) == pytest.approx([1.0, -2.0, -3.0])
    assert F.flu_to_frd([0.0, 0.0, 9.81]) == pytest.approx([0.0, 0.0, -9.81])
    v = RNG.normal(size=(7, 3))
    assert F.ned_to_enu(F.enu_to_ned(v)) == pytest.approx(v)
    assert F.frd_to_flu(F.flu_to_frd(v)) == pytest.approx(v)


def test_quaternion_conversion_matches_rotation_matrices():
    q = _rand_quat(20)
    C = np.diag([1.0, -1.0, -1.0])
    Rn = quat_to_rotmat(F.quat_enu_to_ned(q))
    assert Rn == pytest.approx(C @ quat_to_rotmat(q) @ C)
    assert F.quat_ned_to_enu(F.quat_enu_to_ned(q)) == pytest.approx(q)
    # a body vector converted either way lands on the same world vector
    vb = RNG.normal(size=(20, 3))
    w_enu = np.einsum("nij,nj->ni", quat_to_rotmat(q), vb)
    w_ned = np.einsum("nij,nj->ni", Rn, F.flu_to_frd(vb))
    assert F.enu_to_ned(w_enu) == pytest.approx(w_ned)


def test_known_yaw_and_pitch():
    # 30 deg counter-clockwise (ENU yaw +30) is NED yaw -30
    q_enu = np.array([0.0, 0.0, np.sin(np.radians(15)), np.cos(np.radians(15))])
    assert np.degrees(quat_to_euler(F.quat_enu_to_ned(q_enu))) == pytest.approx([0, 0, -30])
    # nose up 10 deg: FLU pitch -10 (right-hand about +y left), legacy pitch +10, NED pitch +10
    q_enu = np.array([0.0, np.sin(np.radians(-5)), 0.0, np.cos(np.radians(-5))])
    e_ned = np.degrees(quat_to_euler(F.quat_enu_to_ned(q_enu)))
    assert e_ned == pytest.approx([0, 10, 0])
    nose = quat_to_rotmat(F.quat_enu_to_ned(q_enu)) @ [1.0, 0, 0]
    assert nose[2] < 0  # nose points up (negative down)
    assert F.legacy_pitch_to_ned(10.0) == pytest.approx(10.0)
    assert F.euler_enu_to_ned(np.radians([0, -10, 30])) == pytest.approx(np.radians([0, 10, -30]))


def test_euler_round_trips_and_fw_attitude():
    e = RNG.uniform(-1, 1, size=(10, 3))
    assert F.euler_ned_to_enu(F.euler_enu_to_ned(e)) == pytest.approx(e)
    # Euler conversion agrees with the quaternion conversion
    q = euler_to_quat(F.euler_ned_to_enu(e))  # ZYX of the ENU/FLU attitude
    assert quat_to_euler(F.quat_enu_to_ned(q)) == pytest.approx(e)
    ned = F.fw_attitude_to_ned(5.0, 10.0, 90.0)
    assert ned == pytest.approx(np.radians([5.0, 10.0, -90.0]))
    back = F.ned_to_fw_attitude(ned)
    assert np.array(back) == pytest.approx([5.0, 10.0, 90.0])
    assert F.ned_pitch_to_legacy(F.legacy_pitch_to_ned(e[:, 1])) == pytest.approx(e[:, 1])


def test_body_rates_and_accelerometer():
    assert F.gyro_fw_to_frd([180.0, 90.0, -45.0]) == pytest.approx([np.pi, -np.pi / 2, np.pi / 4])
    w = RNG.normal(size=(5, 3))
    assert F.gyro_fw_to_frd(F.frd_to_gyro_fw(w)) == pytest.approx(w)
    # at rest acc.z = +1 g in FLU -> specific force (0, 0, -g) FRD
    assert F.acc_fw_to_frd([0.0, 0.0, 1.0]) == pytest.approx([0.0, 0.0, -9.81])
    assert F.frd_to_acc_fw(F.acc_fw_to_frd(w)) == pytest.approx(w)


def test_cflib_rpyt_pitch_negation():
    r, p, y = F.ned_to_cflib_rpyt(np.radians(5.0), np.radians(10.0), np.radians(30.0))
    assert (r, p, y) == pytest.approx((5.0, -10.0, 30.0))
    # cflib then packs -pitch: the packet carries +10 = NED pitch in degrees
    back = F.cflib_rpyt_to_ned(r, p, y)
    assert np.array(back) == pytest.approx(np.radians([5.0, 10.0, 30.0]))


def test_thrust_command():
    hover = 0.029 * 9.81
    c = F.collective_thrust_to_cmd(hover)
    assert c == pytest.approx(hover / 0.48 * 65535)
    assert 38000 < c < 40000
    assert F.cmd_to_collective_thrust(c) == pytest.approx(hover)
    assert F.collective_thrust_to_cmd([-1.0, 10.0]) == pytest.approx([0.0, 65535.0])
    assert F.cmd_to_collective_thrust(65535) == pytest.approx(0.48)


def test_state_estimate_z():
    p = F.state_z_pos_to_ned([1000, -500, 1200])
    assert p == pytest.approx([1.0, 0.5, -1.2])
    assert F.ned_pos_to_state_z(p).tolist() == [1000, -500, 1200]
    assert F.ned_pos_to_state_z([40.0, -40.0, 0.0001]).tolist() == [32767, 32767, 0]
    assert F.ned_pos_to_state_z([0.0019, -0.0019, 0.0]).tolist() == [1, 1, 0]  # truncation
    assert F.state_z_vel_to_ned(F.ned_vel_to_state_z([0.25, -0.5, 1.0])) == pytest.approx([0.25, -0.5, 1.0])
    # hover: az = +9810 mm/s^2 means zero kinematic acceleration
    assert F.state_z_acc_to_ned([0, 0, 9810]) == pytest.approx([0, 0, 0])
    assert F.state_z_acc_to_ned([0, 0, 10810]) == pytest.approx([0, 0, -1.0])  # accelerating up
    a = np.array([0.3, -0.2, 0.5])
    assert F.state_z_acc_to_ned(F.ned_acc_to_state_z(a)) == pytest.approx(a, abs=1e-3)
    # rates: rateRoll = gyro.x, ratePitch = -gyro.y, rateYaw = gyro.z (FLU) [mrad/s]
    gyro_deg = np.array([10.0, 20.0, 30.0])
    z = gyro_deg * np.pi / 180 * 1000 * np.array([1, -1, 1])
    assert F.state_z_rates_to_frd(z) == pytest.approx(F.gyro_fw_to_frd(gyro_deg))
    pqr = np.array([0.1, -0.2, 0.3])
    assert F.state_z_rates_to_frd(F.frd_rates_to_state_z(pqr)) == pytest.approx(pqr, abs=1e-3)


def test_compressed_quaternion_known_values_and_cflib():
    assert int(F.quat_compress([0.0, 0.0, 0.0, 1.0])) == 3 << 30
    # -q is folded to +q; zero components then carry a set sign bit (as the C code does)
    assert int(F.quat_compress([0.0, 0.0, 0.0, -1.0])) == (3 << 30) | (1 << 29) | (1 << 19) | (1 << 9)
    assert np.abs(F.quat_decompress(F.quat_compress([0.0, 0.0, 0.0, -1.0]))) == pytest.approx([0, 0, 0, 1])
    q = _rand_quat(200)
    comp = F.quat_compress(q)
    assert comp.dtype == np.uint32
    for qi, ci in zip(q[:50], comp[:50]):
        assert int(ci) == compress_quaternion(qi)  # cflib's independent implementation
        assert F.quat_decompress(ci) == pytest.approx(decompress_quaternion(int(ci)))
    dq = F.quat_decompress(comp)
    # same rotation up to sign, 9-bit precision
    err = np.minimum(np.linalg.norm(dq - q, axis=1), np.linalg.norm(dq + q, axis=1))
    assert err.max() < 4e-3
    assert np.linalg.norm(dq, axis=1) == pytest.approx(1.0)


def test_fw_state_to_ned_equals_the_separate_conversions():
    rng = np.random.default_rng(7)
    v = rng.normal(size=13)
    out = F.fw_state_to_ned(v)
    np.testing.assert_allclose(out[0:3], F.enu_to_ned(v[0:3]))
    np.testing.assert_allclose(out[3:6], F.enu_to_ned(v[3:6]))
    np.testing.assert_allclose(out[6:9], F.fw_world_acc_to_ned(v[6:9]))
    np.testing.assert_allclose(out[9:13], F.quat_enu_to_ned(v[9:13]))
    # 1 m up (ENU z) is -1 m in NED; 0.1 g forward acceleration is 0.981 m/s^2 north
    e = F.fw_state_to_ned([0, 0, 1, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 1])
    assert e[2] == -1.0 and abs(e[6] - 0.981) < 1e-12 and e[12] == 1.0


def test_decompress_of_a_word_no_compression_produces_is_finite():
    # 0xFFFFFFFF: three magnitudes 511 (squares sum 1.5); cflib alone gives NaN for the largest
    q = F.quat_decompress(np.array([0xFFFFFFFF, 3 << 30], dtype=np.uint32))
    assert np.isfinite(q).all()
    assert q[1] == pytest.approx([0.0, 0.0, 0.0, 1.0])
