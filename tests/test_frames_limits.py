"""Boundary conversions at their edges: int16 saturation and truncation on both signs, the
half-open angle wraps, and the link-layer unit helpers' known values."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cfindi import frames as F


def test_int16_saturates_on_both_sides_and_truncates_toward_zero() -> None:
    out = F.to_int16([1e6, -1e6, 32767.9, -32768.9, 1.9, -1.9, -0.4])
    assert out.dtype == np.int16
    assert out.tolist() == [32767, -32768, 32767, -32768, 1, -1, 0]
    # a NED position 40 m up / 40 m south saturates the mm fields on the negative side too
    assert F.ned_pos_to_state_z([-40.0, 40.0, 40.0]).tolist() == [-32768, -32768, -32768]
    # -1.9 mm/s truncates to -1, not -2 (the firmware's float -> int16_t cast)
    assert F.ned_vel_to_state_z([-0.0019, 0.0, 0.0]).tolist() == [-1, 0, 0]


def test_angle_wraps_are_half_open() -> None:
    np.testing.assert_allclose(F.wrap_pi([math.pi, -math.pi, 3 * math.pi / 2, 0.25]),
                               [-math.pi, -math.pi, -math.pi / 2, 0.25], atol=1e-12)
    np.testing.assert_allclose(F.wrap_180([180.0, -180.0, 270.0, -190.0, 359.0, 45.0]),
                               [-180.0, -180.0, -90.0, 170.0, -1.0, 45.0], atol=1e-12)


def test_state_z_link_helpers_known_values() -> None:
    np.testing.assert_allclose(F.state_z_mm_to_m([1250, -30, 0]), [1.25, -0.03, 0.0], rtol=1e-15)
    # ax/ay carry no gravity: 981 mm/s^2 is 0.1 g; az with gravity: 9810 + 981 is +0.1 g
    assert F.state_z_acc_to_fw_g(981) == pytest.approx(0.1, rel=1e-12)
    assert F.state_z_acc_to_fw_g(10791, includes_gravity=True) == pytest.approx(0.1, rel=1e-12)
    assert F.state_z_acc_to_fw_g(0, includes_gravity=True) == pytest.approx(-1.0)  # free fall



def test_invalid_compressed_word_decodes_with_a_zero_largest_component() -> None:
    # 0xFFFFFFFF: index 3 (w largest), the three others at magnitude 511/511 * 1/sqrt(2) with
    # their sign bits set; their squares sum to 1.5 > 1, so w = sqrt(1 - 1.5) has no value: 0
    q = F.quat_decompress(np.uint32(0xFFFFFFFF))
    np.testing.assert_allclose(q, [-1 / math.sqrt(2)] * 3 + [0.0], atol=1e-12)


def test_zero_or_negative_thrust_command_is_zero_thrust() -> None:
    np.testing.assert_array_equal(F.cmd_to_collective_thrust([0, -500]), [0.0, 0.0])
    assert F.cmd_to_collective_thrust(70000) == pytest.approx(0.48)  # saturates at 4 x 0.12 N


def test_state_z_rates_known_values() -> None:
    # FRD p, q, r [rad/s] -> rateRoll, ratePitch, rateYaw [mrad/s]: r is negated (FLU yaw)
    assert F.frd_rates_to_state_z([1.0, -2.0, 0.5]).tolist() == [1000, -2000, -500]


def test_fw_attitude_batches_along_the_last_axis() -> None:
    roll = np.array([0.0, 10.0, -20.0, 30.0, 5.0])
    e = F.fw_attitude_to_ned(roll, 2.0 * roll, -roll)  # deg; legacy pitch; ENU yaw
    assert e.shape == (5, 3)
    np.testing.assert_allclose(e[3], np.radians([30.0, 60.0, 30.0]))


def test_compressed_quaternions_keep_any_batch_shape() -> None:
    rng = np.random.default_rng(3)
    q = rng.normal(size=(2, 3, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    words = F.quat_compress(q)
    assert words.shape == (2, 3) and words.dtype == np.uint32
    assert int(words[1, 2]) == int(F.quat_compress(q[1, 2]))
    back = F.quat_decompress(words)
    assert back.shape == (2, 3, 4)
    assert np.all(np.abs(np.abs(np.sum(back * q, axis=-1)) - 1.0) < 1e-4)  # same rotations
