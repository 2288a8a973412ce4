"""frames section 11 (firmware-form controller inputs) against the elementary conversions."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from cfindi import frames as F


def test_quat_ned_to_euler_matches_scipy() -> None:
    q = Rotation.random(50, random_state=2).as_quat()
    e = F.quat_ned_to_euler(q)
    np.testing.assert_allclose(e[:, ::-1], Rotation.from_quat(q).as_euler("ZYX"), atol=1e-10)


def test_ned_state_to_fw_hover_and_signs() -> None:
    # nose-up pitch 10 deg, heading 30 deg clockwise (NED), rolling right at 1 rad/s
    q = Rotation.from_euler("ZYX", [np.radians(30), np.radians(10), 0.0]).as_quat()
    out = F.ned_state_to_fw(np.array([1.0, 2.0, -0.5]), np.array([0.1, 0.2, -0.3]), q,
                            np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, -9.81]))
    np.testing.assert_allclose(out[0:3], [1.0, -2.0, 0.5])  # z up
    np.testing.assert_allclose(out[3:6], [0.1, -0.2, 0.3])
    np.testing.assert_allclose(out[6:9], [0.0, 10.0, -30.0], atol=1e-9)  # legacy pitch +, ENU yaw
    np.testing.assert_allclose(out[9:12], [np.degrees(1.0), 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(out[12:15], [0.0, 0.0, 1.0])  # +1 g on FLU z at rest
    # composition of the elementary conversions, batched
    rng = np.random.default_rng(0)
    qs = Rotation.random(7, random_state=1).as_quat()
    p, v, w, f = (rng.normal(size=(7, 3)) for _ in range(4))
    o = F.ned_state_to_fw(p, v, qs, w, f)
    r, pl, y = F.ned_to_fw_attitude(F.quat_ned_to_euler(qs))
    np.testing.assert_allclose(o[:, 6], r)
    np.testing.assert_allclose(o[:, 7], pl)
    np.testing.assert_allclose(o[:, 8], y)
    np.testing.assert_allclose(F.gyro_fw_to_frd(o[:, 9:12]), w, atol=1e-12)
    np.testing.assert_allclose(F.acc_fw_to_frd(o[:, 12:15]), f, atol=1e-12)


def test_position_setpoint_to_fw() -> None:
    pos, yaw = F.ned_position_setpoint_to_fw(np.array([1.0, 2.0, -1.5]), np.radians(45.0))
    np.testing.assert_allclose(pos, [1.0, -2.0, 1.5])
    assert yaw == -45.0 or np.isclose(yaw, -45.0)


def test_row_kernel_equals_numpy_path() -> None:
    rng = np.random.default_rng(5)
    n = 9
    q = Rotation.random(n, random_state=3).as_quat()
    p, v, w, f = (rng.normal(size=(n, 3)) for _ in range(4))
    out = np.empty((n, 16))
    F.ned_state_to_fw_rows(p, v, q, w, f, 9.81, out)
    np.testing.assert_allclose(out[:, :15], F.ned_state_to_fw(p, v, q, w, f), atol=1e-11)
