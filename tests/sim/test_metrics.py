"""Metrics on signals with known answers."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.sim.metrics import find_steps, recovery_time, rms, step_metrics


def test_first_order_step():
    tau = 0.5
    t = np.linspace(0, 10, 100001)
    y = np.where(t >= 1.0, 2.0 * (1 - np.exp(-(t - 1.0) / tau)), 0.0)
    m = step_metrics(t, y, 1.0, 0.0, 2.0)
    assert m["rise_time_s"] == pytest.approx(tau * np.log(9), abs=1e-3)  # 10 -> 90 %
    assert m["settling_time_2pct_s"] == pytest.approx(tau * np.log(50), abs=1e-3)
    assert m["overshoot_pct"] == 0.0
    assert m["steady_state_error"] < 1e-6


def test_second_order_overshoot_and_negative_step():
    zeta, wn = 0.5, 4.0
    t = np.linspace(0, 10, 200001)
    wd = wn * np.sqrt(1 - zeta ** 2)
    s = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta ** 2) * np.sin(wd * t))
    y = 3.0 - 2.0 * s  # step from 3 to 1
    m = step_metrics(t, y, 0.0, 3.0, 1.0)
    assert m["overshoot_pct"] == pytest.approx(100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta ** 2)), rel=1e-3)
    assert m["peak"] < 1.0
    # not settled segment -> None
    assert step_metrics(t, y, 0.0, 3.0, 1.0, t_end=0.5)["settling_time_2pct_s"] is None
    with pytest.raises(ConfigError):
        step_metrics(t, y, 0.0, 1.0, 1.0)


def test_find_steps_rms_recovery():
    t = np.arange(0, 10, 0.01)
    ref = np.where(t < 2, 0.0, np.where(t < 5, 1.0, -0.5))
    steps = find_steps(t, ref)
    assert [(round(a, 6), b, c) for a, b, c, _ in steps] == [(2.0, 0.0, 1.0), (5.0, 1.0, -0.5)]
    assert rms(np.full((10, 3), 2.0)) == pytest.approx(np.sqrt(12))
    err = np.where((t > 3) & (t < 3.4), 1.0, 0.01)
    assert recovery_time(t, err, 3.0, 0.1) == pytest.approx(0.4, abs=0.011)
    assert np.isnan(recovery_time(t, np.ones_like(t), 3.0, 0.1))


def test_moving_average_and_smoothed_recovery():
    from cfindi.sim.metrics import moving_average

    y = np.arange(10.0)
    assert moving_average(y, 3)[1:-1] == pytest.approx(y[1:-1])
    assert moving_average(np.ones(7), 4) == pytest.approx(np.ones(7))
    t = np.arange(0, 4, 0.002)
    rng = np.random.default_rng(0)
    err = np.where(t < 1.3, 1.0, 0.0) + 0.1 * rng.standard_normal(t.size)
    raw = recovery_time(t, err, 1.0, 0.1)  # raw noise keeps leaving the band until the end
    assert np.isnan(raw) or raw > 2.5
    assert recovery_time(t, err, 1.0, 0.1, smooth_s=0.05) == pytest.approx(0.33, abs=0.04)
