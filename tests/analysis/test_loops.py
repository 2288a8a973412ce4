"""Closed-loop INDI transfer functions: limiting cases, DC gains, and a sample-by-sample loop."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.analysis.loops import (AxisModel, close_velocity_loop,
                                   recovery_time, seed_eq41, volodscoi_eq41)
from cfindi.analysis.tf import Tf
from cfindi.control.filters import actuator_alpha, butterworth2_fw_coeffs


def _same(a: Tf, b: Tf, n: int = 600) -> float:
    return float(np.max(np.abs(a.impulse(n) - b.impulse(n))))


def test_perfect_model_reduces_to_actuator():
    """K = 1 and F = H·M·P: ν -> y is exactly A(z), d -> y is 1 − z⁻¹AH (Smeur eqs 26-27)."""
    m = AxisModel(tau_true=0.0625, alpha_model=actuator_alpha(0.0625, 0.002), meas_delay=1,
                  model_delay=1)
    lp = m.loop()
    A, H, z1 = m.A_model(), m.H(), Tf.delay(1, m.dt)
    assert _same(lp.ref, A) < 1e-12
    assert _same(lp.dist, 1.0 - z1 * A * H) < 1e-12
    # and it is the corrected Eq 4.1 form with K = 1
    assert _same(lp.ref, volodscoi_eq41(A, H, 1.0).ref) < 1e-12


def test_seed_eq41_does_not_reduce_to_actuator():
    m = AxisModel()
    A, H = m.A_model(), m.H()
    err = _same(seed_eq41(A, H, 1.0).ref, A)
    assert err > 1e-4      # structurally different (about 1 % of the step response)


@pytest.mark.parametrize("K", [0.85, 1.0, 1.15])
def test_dc_gains(K):
    for lp in (AxisModel(K=K).loop(), volodscoi_eq41(AxisModel().A_model(), AxisModel().H(), K)):
        assert lp.ref.dcgain() == pytest.approx(1.0, abs=1e-9)
        assert lp.dist.dcgain() == pytest.approx(0.0, abs=1e-9)
        assert lp.ref.is_stable()


def _biquad(c, x, h):
    y = c[0] * x + c[1] * h[0] + c[2] * h[1] - c[3] * h[2] - c[4] * h[3]
    h[1], h[0], h[3], h[2] = h[0], x, h[2], y
    return y


@pytest.mark.parametrize("K, meas_delay, model_delay", [(0.87, 0, 0), (1.1, 1, 1), (0.9, 1, 0)])
def test_transfer_function_matches_the_loop_run_sample_by_sample(K, meas_delay, model_delay):
    """Run the INDI difference equations literally and compare with the derived closed loop."""
    m = AxisModel(K=K, tau_true=0.05, alpha_model=0.03149, meas_delay=meas_delay,
                  model_delay=model_delay)
    dt, n = m.dt, 800
    a_true = actuator_alpha(m.tau_true, dt)
    c = butterworth2_fw_coeffs(8.0, dt)
    rng = np.random.default_rng(3)
    nu = np.cumsum(rng.normal(size=n)) * 0.1
    d = np.where(np.arange(n) > 100, -1.4, 0.0)
    act = 0.0       # true actuator state (effect of past commands)
    act_m = 0.0     # controller's actuator model state
    hy, hu = [0.0] * 4, [0.0] * 4
    ybuf, ubuf = [0.0] * 4, [0.0] * 4
    y = np.zeros(n)
    for k in range(n):
        y[k] = K * act + d[k]
        ybuf = [y[k]] + ybuf[:-1]
        ym = ybuf[meas_delay]
        yf = _biquad(c, ym, hy)
        uf = _biquad(c, ubuf[model_delay], hu) if model_delay else _biquad(c, act_m, hu)
        u = uf + nu[k] - yf
        # propagate: plant actuator and model with the command of this step
        act = act + a_true * (u - act)
        ubuf = [act_m + m.alpha_model * (ubuf[0] - act_m) if model_delay else 0.0] + ubuf[:-1]
        act_m = act_m + m.alpha_model * (u - act_m)
        if model_delay:
            ubuf[0] = act_m
    y_tf = m.loop().response(nu, d)
    np.testing.assert_allclose(y, y_tf, atol=1e-9 * max(1.0, np.max(np.abs(y))))


def test_velocity_loop_rejects_a_mass_step():
    lp = AxisModel(K=29 / 34).loop()
    g = close_velocity_loop(lp, k_v=5.0, k_p=1.0)
    y = g.step(3000) * -1.4
    assert g.is_stable()
    assert abs(y[-1]) < 1e-3 and y[0] == pytest.approx(-1.4)


def test_recovery_time():
    t = np.arange(100) * 0.01
    e = np.exp(-t / 0.1)
    assert recovery_time(t, e, 0.0, 0.05) == pytest.approx(0.30, abs=0.011)
    assert np.isnan(recovery_time(t, np.ones(100), 0.0, 0.5))


@pytest.mark.parametrize("meas_delay, model_delay", [(0, 0), (1, 1)])
def test_time_domain_axis_equals_transfer_function_for_constant_K(meas_delay, model_delay):
    from cfindi.analysis.loops import simulate_axis

    m = AxisModel(K=0.88, tau_true=0.045, meas_delay=meas_delay, model_delay=model_delay)
    rng = np.random.default_rng(5)
    nu = rng.normal(size=700)
    d = np.where(np.arange(700) > 50, 1.4, 0.0)
    y, _ = simulate_axis(m, nu, d)
    np.testing.assert_allclose(y, m.loop().response(nu, d), atol=1e-9)


def test_thesis_recovery_about_half_a_second_with_its_printed_filter():
    """Thesis §4.1: measured v̇ back on the expected track after ≈ 0.5 s. The derived d -> v̇ of
    the acceleration loop gives that with the text's T0 filter (ωn = 8 rad/s, ζ = 0.707), and
    ≈ 0.2 s with the 50 rad/s filter of the Simulink model / firmware."""
    t = np.arange(1500) * 0.002
    alpha = actuator_alpha(0.0617, 0.002)
    rec = {}
    for wn, zeta in ((8.0, 0.707), (50.0, 0.55)):
        m = AxisModel(tau_true=0.0617, alpha_model=alpha, filt_hz=None, wn=wn, zeta=zeta,
                      K=40 / 45)
        rec[wn] = recovery_time(t, m.loop().dist.step(t.size), 0.0, 0.1)
    assert 0.4 < rec[8.0] < 0.6
    assert 0.15 < rec[50.0] < 0.25
