"""Moore-Penrose pseudo-inverse, 4x4 solve, Euler/rotation helpers of the INDI kernels."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cfindi.control.mathutil import euler_rotmat, pinv3, quat_rotate, quat_to_euler, solve4, wrap_pi


def _pinv(G: np.ndarray) -> tuple[np.ndarray, int]:
    out = np.empty((3, 3))
    rank = pinv3(np.ascontiguousarray(G), out, 1e-7, np.empty(24))
    return out, rank


def _penrose(G: np.ndarray, P: np.ndarray) -> None:
    np.testing.assert_allclose(G @ P @ G, G, atol=1e-9 * max(1.0, np.abs(G).max()))
    np.testing.assert_allclose(P @ G @ P, P, atol=1e-9 * max(1.0, np.abs(P).max()))
    np.testing.assert_allclose((G @ P).T, G @ P, atol=1e-9)
    np.testing.assert_allclose((P @ G).T, P @ G, atol=1e-9)


def test_pinv3_matches_numpy_and_penrose_identities_full_rank() -> None:
    rng = np.random.default_rng(1)
    for _ in range(200):
        G = rng.normal(size=(3, 3)) * rng.uniform(0.1, 30.0, size=3)  # column scales like G_outer
        P, rank = _pinv(G)
        assert rank == 3
        np.testing.assert_allclose(P, np.linalg.pinv(G), rtol=1e-7, atol=1e-9)
        _penrose(G, P)


@pytest.mark.parametrize("rank_wanted", [1, 2])
def test_pinv3_rank_deficient(rank_wanted: int) -> None:
    rng = np.random.default_rng(rank_wanted)
    for _ in range(50):
        A = rng.normal(size=(3, rank_wanted))
        B = rng.normal(size=(rank_wanted, 3))
        G = A @ B
        P, rank = _pinv(G)
        assert rank == rank_wanted
        np.testing.assert_allclose(P, np.linalg.pinv(G, rcond=1e-10), atol=1e-7)
        _penrose(G, P)


def test_pinv3_zero_thrust_outer_G() -> None:
    # at T0 = 0 the angle columns of G vanish: the pseudo-inverse still gives the thrust increment
    from cfindi.control.indi_outer import outer_G

    G = outer_G(np.array(0.0), np.array(0.0), np.array(0.3), np.array(0.0), 0.03)
    P, rank = _pinv(G)
    assert rank == 1
    np.testing.assert_allclose(P, np.linalg.pinv(G), atol=1e-12)
    assert P[2] @ np.array([0.0, 0.0, -1.0]) > 0  # "accelerate up" -> more thrust
    np.testing.assert_allclose(P[:2], 0.0, atol=1e-15)
    _pinv(np.zeros((3, 3)))  # all-zero matrix: rank 0, no exception


def test_solve4() -> None:
    rng = np.random.default_rng(3)
    for _ in range(100):
        M = rng.normal(size=(4, 4))
        b = rng.normal(size=4)
        x = np.empty(4)
        assert solve4(M.copy(), b.copy(), x)
        np.testing.assert_allclose(x, np.linalg.solve(M, b), rtol=1e-9, atol=1e-9)
    assert not solve4(np.zeros((4, 4)), np.ones(4), np.empty(4))


def test_euler_and_rotation_against_scipy() -> None:
    rng = np.random.default_rng(4)
    for q in Rotation.random(100, random_state=5).as_quat():
        phi, theta, psi = quat_to_euler(*q)
        zyx = Rotation.from_quat(q).as_euler("ZYX")
        np.testing.assert_allclose([psi, theta, phi], zyx, atol=1e-9)
        R = np.empty((3, 3))
        euler_rotmat(phi, theta, psi, R)
        np.testing.assert_allclose(R, Rotation.from_quat(q).as_matrix(), atol=1e-12)
        v = rng.normal(size=3)
        out = np.empty(3)
        quat_rotate(*q, v, out)
        np.testing.assert_allclose(out, Rotation.from_quat(q).apply(v), atol=1e-12)


def test_wrap_pi() -> None:
    for a in np.linspace(-20, 20, 97):
        w = wrap_pi(a)
        assert -np.pi <= w < np.pi
        assert np.cos(w) == pytest.approx(np.cos(a)) and np.sin(w) == pytest.approx(np.sin(a), abs=1e-12)
