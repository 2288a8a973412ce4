"""The filter designers at their limits: the Nyquist boundary, and the DC gain the thesis's
misprinted eq 3.8 gives (derived by hand, not from the code)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cfindi.control import filters as F
from cfindi.errors import ConfigError

TS = 1.0 / 500.0
NYQUIST = math.pi / TS  # 1570.8 rad/s at 500 Hz


@pytest.mark.parametrize("factor", [1.0, 1.02, 1.3])
def test_lowpass_at_or_above_nyquist_is_refused(factor: float) -> None:
    with pytest.raises(ConfigError, match="Nyquist"):
        F.lowpass2_coeffs(NYQUIST * factor, 0.7, TS)


def test_lowpass_just_below_nyquist_is_a_unit_gain_filter() -> None:
    c = F.lowpass2_coeffs(NYQUIST * 0.98, 0.7, TS)
    assert np.all(np.isfinite(c))
    b, a = F.lowpass2_tf(c)
    assert np.sum(b) / np.sum(a) == pytest.approx(1.0, abs=1e-9)
    assert np.all(np.abs(np.roots(a)) < 1.0)  # stable


@pytest.mark.parametrize("wn,zeta", [(50.0, 0.55), (20.0, 0.9)])
def test_printed_eq_3_8_dc_gain_is_2k_over_k_plus_2zeta(wn: float, zeta: float) -> None:
    # with the printed d1 = -2/K^2 + 4 zeta/K: d0 + d1 + d2 = 2 + 4 zeta/K, numerator sum 4,
    # so H(1) = 4 / (2 + 4 zeta/K) = 2K / (K + 2 zeta) (far below 1 for wn Ts << 1)
    k = math.tan(wn * TS / 2.0)
    c = F.lowpass2_coeffs_thesis_printed(wn, zeta, TS)
    dc = np.sum(c[:3]) / (1.0 + c[3] + c[4])
    assert dc == pytest.approx(2.0 * k / (k + 2.0 * zeta), rel=1e-9)


@pytest.mark.parametrize("k", [None, 2.5])
def test_actuator_tf_dc_gain_is_k_default_one(k: float | None) -> None:
    num, den = F.actuator_tf(0.05, TS) if k is None else F.actuator_tf(0.05, TS, k)
    assert np.sum(num) / np.sum(den) == pytest.approx(1.0 if k is None else k, rel=1e-12)


def test_fast_actuator_covers_most_of_a_step_in_one_sample() -> None:
    # tau = Ts/2: alpha = 1 - exp(-2) = 0.8647 (above 1/2, where 1 - e and other forms part ways)
    assert F.actuator_alpha(TS / 2.0, TS) == pytest.approx(1.0 - math.exp(-2.0), rel=1e-12)
    y = F.actuator_filter(TS / 2.0, TS, np.ones(3))
    np.testing.assert_allclose(y, [0.0, 1.0 - math.exp(-2.0), 1.0 - math.exp(-4.0)], rtol=1e-12)


def test_actuator_filter_runs_along_axis_0_for_every_channel() -> None:
    n = 40
    u = np.stack([np.ones(n), np.linspace(0.0, 2.0, n), -np.ones(n)], axis=1)  # (40, 3) commands
    y = F.actuator_filter(0.03, TS, u, y0=0.5)
    assert y.shape == (n, 3)
    for i in range(3):
        np.testing.assert_allclose(y[:, i], F.actuator_filter(0.03, TS, u[:, i], y0=0.5), rtol=1e-15)
    np.testing.assert_array_equal(y[0], [0.5, 0.5, 0.5])  # starts at y0
