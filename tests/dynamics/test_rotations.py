"""quat_to_euler (one kernel, scalar and batched) against scipy's ZYX decomposition."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cfindi.dynamics.rotations import euler_to_quat, quat_to_euler, quat_to_euler_scalar


def test_matches_scipy_for_random_attitudes_any_batch_shape() -> None:
    rng = np.random.default_rng(7)
    q = Rotation.random(60, random_state=rng).as_quat().reshape(3, 4, 5, 4)
    want = Rotation.from_quat(q.reshape(-1, 4)).as_euler("ZYX")[:, ::-1].reshape(3, 4, 5, 3)
    got = quat_to_euler(q)
    assert got.shape == (3, 4, 5, 3)
    np.testing.assert_allclose(got, want, atol=1e-9)
    one = quat_to_euler_scalar(*q[1, 2, 3])
    np.testing.assert_allclose(one, want[1, 2, 3], atol=1e-9)
    assert quat_to_euler(q[0, 0, 0]).shape == (3,)


def test_round_trip_and_pitch_clipped_at_the_pole() -> None:
    e = np.array([0.3, -0.7, 2.5])
    np.testing.assert_allclose(quat_to_euler(euler_to_quat(e)), e, atol=1e-12)
    # slightly denormalised quaternion at +90° pitch: sin(pitch) > 1 is clipped, not NaN
    q = euler_to_quat(np.array([0.0, np.pi / 2, 0.0])) * (1.0 + 1e-9)
    assert quat_to_euler(q)[1] == pytest.approx(np.pi / 2)
