"""H(z) and A(z) against scipy.signal, unit DC gain, firmware coefficients, the eq 3.8 misprint."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from cfindi.control import filters as F
from cfindi.errors import ConfigError

TS = 1.0 / 500.0


def _prewarped_bilinear(wn: float, zeta: float, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Independent reference: analog H with ωn prewarped, then scipy.signal.bilinear."""
    wa = 2.0 / ts * math.tan(wn * ts / 2.0)
    return signal.bilinear([wa**2], [1.0, 2.0 * zeta * wa, wa**2], fs=1.0 / ts)


@pytest.mark.parametrize("wn,zeta", [(50.0, 0.55), (2 * math.pi * 8, 1 / math.sqrt(2)), (8.0, 0.707),
                                     (300.0, 0.9)])
def test_lowpass_matches_scipy_bilinear_with_prewarp(wn: float, zeta: float) -> None:
    b, a = F.lowpass2_tf(F.lowpass2_coeffs(wn, zeta, TS))
    bs, as_ = _prewarped_bilinear(wn, zeta, TS)
    np.testing.assert_allclose(b, bs / as_[0], rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(a, as_ / as_[0], rtol=1e-10, atol=1e-15)


def test_butterworth_case_equals_scipy_butter() -> None:
    fc = 8.0
    b, a = F.lowpass2_tf(F.lowpass2_coeffs(2 * math.pi * fc, 1 / math.sqrt(2), TS))
    bb, ab = signal.butter(2, fc, btype="low", fs=1.0 / TS)
    np.testing.assert_allclose(b, bb, rtol=1e-10)
    np.testing.assert_allclose(a, ab, rtol=1e-10)


@pytest.mark.parametrize("wn,zeta", [(50.0, 0.55), (8.0, 0.707), (120.0, 1.0)])
def test_unit_dc_gain_and_prewarped_gain_at_wn(wn: float, zeta: float) -> None:
    c = F.lowpass2_coeffs(wn, zeta, TS)
    b, a = F.lowpass2_tf(c)
    assert np.sum(b) / np.sum(a) == pytest.approx(1.0, abs=1e-12)
    # prewarping: |H(e^{jωn Ts})| equals the analog |H(jωn)| = 1/(2ζ)
    _, h = signal.freqz(b, a, worN=[wn], fs=2 * math.pi / TS)
    assert abs(h[0]) == pytest.approx(1.0 / (2.0 * zeta), rel=1e-9)


def test_thesis_eq_3_8_as_printed_has_wrong_dc_gain() -> None:
    c = F.lowpass2_coeffs_thesis_printed(50.0, 0.55, TS)
    dc = np.sum(c[:3]) / (1.0 + c[3] + c[4])
    assert abs(dc - 1.0) > 0.5  # the printed d1 is a misprint
    assert np.allclose(c[[0, 1, 2, 4]], F.lowpass2_coeffs(50.0, 0.55, TS)[[0, 1, 2, 4]])


def test_firmware_8hz_coefficients() -> None:
    c = F.butterworth2_fw_coeffs(8.0, TS)
    np.testing.assert_allclose(c, [0.0023572, 0.0047144, 0.0023572, -1.8580421, 0.8674709],
                               atol=6e-8)
    # same filter as the thesis form with ζ = 1/(2Q), ωn = 2π·8
    np.testing.assert_allclose(c, F.lowpass2_coeffs(2 * math.pi * 8, 1 / (2 * 0.7071), TS), rtol=1e-12)


def test_kernel_step_response_equals_lfilter() -> None:
    c = F.lowpass2_coeffs(50.0, 0.55, TS)
    x = np.ones((400, 2))
    x[:, 1] = np.sin(np.arange(400) * 0.05)
    y = F.lowpass2_filter(c, x)
    b, a = F.lowpass2_tf(c)
    np.testing.assert_allclose(y, signal.lfilter(b, a, x, axis=0), rtol=1e-12, atol=1e-14)
    assert y[-1, 0] == pytest.approx(1.0, abs=1e-6)  # settles at the DC gain
    assert np.max(y[:, 0]) > 1.0  # ζ = 0.55 overshoots a little ...
    assert np.max(y[:, 0]) < 1.15  # ... about exp(-πζ/√(1-ζ²)) = 12.6 %


def test_firmware_filter_group_delay() -> None:
    # firmware-indi.md: DC group delay ≈ 2ζ/ω = 28 ms for the 8 Hz Butterworth
    b, a = F.lowpass2_tf(F.butterworth2_fw_coeffs(8.0, TS))
    _, gd = signal.group_delay((b, a), w=[1e-4], fs=1.0 / TS)
    assert gd[0] * TS == pytest.approx(2 * 0.7071 / (2 * math.pi * 8), rel=0.03)


def test_actuator_zoh_matches_cont2discrete() -> None:
    tau, k = 0.0617, 1.0
    num, den = F.actuator_tf(tau, TS, k)
    nd, dd, _ = signal.cont2discrete(([k], [tau, 1.0]), TS, method="zoh")
    nd = np.ravel(nd)
    np.testing.assert_allclose(num[-1], nd[-1] / dd[0], rtol=1e-12)
    np.testing.assert_allclose(den, dd / dd[0], rtol=1e-12)
    assert F.actuator_alpha(tau, TS) == pytest.approx(0.03190, abs=1e-5)  # firmware-indi.md §6.2


def test_actuator_step_reaches_63_percent_at_tau() -> None:
    tau = 0.062  # 31 samples of 2 ms
    y = F.actuator_filter(tau, TS, np.ones(200))
    n = round(tau / TS)
    assert y[0] == 0.0  # one-sample delay of A(z) = α/(z + α − 1)
    assert y[n] == pytest.approx(1 - math.exp(-1), rel=1e-12)
    assert y[n - 1] < 0.632 < y[n + 1]


def test_firmware_act_dyn_time_constant() -> None:
    # act_dyn = 0.03149 per 2 ms step  <=>  τ = −Ts/ln(1 − α) = 62.5 ms
    tau = -TS / math.log(1 - 0.03149)
    assert tau == pytest.approx(0.0625, abs=2e-4)
    assert F.actuator_alpha(tau, TS) == pytest.approx(0.03149, rel=1e-12)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_filter_parameters_raise(bad: float) -> None:
    with pytest.raises(ConfigError):
        F.lowpass2_coeffs(bad, 0.7, TS)
    with pytest.raises(ConfigError):
        F.actuator_alpha(bad, TS)


def test_cutoff_above_nyquist_raises() -> None:
    with pytest.raises(ConfigError):
        F.lowpass2_coeffs(2 * math.pi * 300, 0.7, TS)


def test_frequency_response_against_analog_and_scipy() -> None:
    wn, zeta = 50.0, 0.55
    b, a = F.lowpass2_tf(F.lowpass2_coeffs(wn, zeta, TS))
    w = np.array([0.5, 2.0, 10.0, 30.0, 50.0, 100.0, 400.0])  # rad/s
    _, hz = signal.freqz(b, a, worN=w, fs=2 * math.pi / TS)
    # bilinear map: H(e^{jωTs}) = H_a(j ωn tan(ωTs/2)/tan(ωnTs/2)) exactly
    wa = wn * np.tan(w * TS / 2) / np.tan(wn * TS / 2)
    _, ha = signal.freqs([wn**2], [1.0, 2 * zeta * wn, wn**2], worN=wa)
    np.testing.assert_allclose(hz, ha, rtol=1e-9, atol=1e-12)
    # well below Nyquist the warping is negligible: |H| within 0.5 % of the analog filter
    _, ha_same = signal.freqs([wn**2], [1.0, 2 * zeta * wn, wn**2], worN=w[:4])
    np.testing.assert_allclose(np.abs(hz[:4]), np.abs(ha_same), rtol=5e-3)
    # low-pass: −40 dB/decade far above ωn
    assert abs(hz[-1]) < (wn / w[-1]) ** 2 * 1.2
