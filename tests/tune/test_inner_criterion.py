"""The tune's judged inner-loop criterion (cfindi.tune.compare.model_reference): on the
firmware's yaw INDI law (firmware-indi.md 1.2 steps 6-12) closed around a linear yaw plant with
rotor inertia, Ω̇ = G1·w + G2_SI·ẇ (w the first-order lagged command, ZOH exact), the
model-following error Ω̇_f − H·A·ν is smallest at the plant's own G1, G2 = G2_SI/Ts and α,
while ν − Ω̇_f is smallest with g2 = 0 and grows with the right g2, and drops with a too slow
actuator model (why it is not judged)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from cfindi.control.filters import butterworth2_fw_coeffs
from cfindi.tune.compare import TS_INDI, model_reference

TS = TS_INDI
TAU = 0.045                       # s, heavy preset
G1 = 0.0016762                    # rad/s² per unit, heavy preset truth (tests/tune/truth.py)
G2_SI = 2.562e-5                  # rad/s² per (unit/s)
ALPHA = 1.0 - math.exp(-TS / TAU)


def _yaw_loop(nu, g1, g2, alpha):
    """Ω̇_f [rad/s²] at 500 Hz of the firmware's yaw increment law on the linear plant."""
    c = butterworth2_fw_coeffs(8.0, TS)
    b, a = c[:3], np.array([1.0, c[3], c[4]])
    hw, hu = [0.0] * 4, [0.0] * 4       # DF-I histories x1, x2, y1, y2

    def bq(h, x):
        y = b[0] * x + b[1] * h[0] + b[2] * h[1] - a[1] * h[2] - a[2] * h[3]
        h[1], h[0], h[3], h[2] = h[0], x, h[2], y
        return y

    big_w = w = uact = du_prev = wf_prev = 0.0
    out = np.empty(len(nu))
    for k, v in enumerate(nu):
        wf = bq(hw, big_w)
        wdf = (wf - wf_prev) / TS
        wf_prev = wf
        uf = bq(hu, uact)
        du = (v - wdf + g2 * du_prev) / (g1 + g2)
        du_prev = du
        uc = uf + du
        uact += alpha * (uc - uact)
        wn = w + ALPHA * (uc - w)                     # the plant's own lag (τ = 45 ms)
        big_w += G1 * (TS * uc - TAU * (wn - w)) + G2_SI * (wn - w)
        w = wn
        out[k] = wdf
    return out


@pytest.fixture(scope="module")
def nu():
    rng = np.random.default_rng(0)
    return 10.0 * lfilter([0.05], [1.0, -0.95], rng.standard_normal(6000))


def _figures(nu, g1, g2, alpha):
    wdf = _yaw_loop(nu, g1, g2, alpha)
    t = np.arange(len(nu))[::5] * TS           # the 100 Hz log of a validation flight
    ref = model_reference(t, nu[::5], alpha, 8.0)
    s = slice(40, None)
    return (float(np.sqrt(np.mean((wdf[::5] - ref)[s] ** 2))),
            float(np.sqrt(np.mean((nu[::5] - wdf[::5])[s] ** 2))))


def test_model_following_is_smallest_at_the_plants_g2_and_tracking_rms_is_not(nu):
    g2_true = G2_SI / TS                       # 0.0128: the firmware's unit, per 2 ms step
    sweep = [0.0, 4.3475e-5, g2_true * ALPHA, g2_true / 4, g2_true / 2, g2_true, 1.5 * g2_true]
    fig = [_figures(nu, G1, g2, ALPHA) for g2 in sweep]
    follow, track = [f[0] for f in fig], [f[1] for f in fig]
    assert int(np.argmin(follow)) == sweep.index(g2_true)
    assert follow[sweep.index(g2_true)] < 0.5 * follow[0]       # g2 = 0 leaves the rotor lead
    assert int(np.argmin(track)) == 0 and track == sorted(track)  # ν − Ω̇_f rewards g2 = 0


def test_model_following_grows_with_the_firmware_default_g1_or_alpha(nu):
    g2 = G2_SI / TS
    right = _figures(nu, G1, g2, ALPHA)
    for g1, alpha in ((0.001497, ALPHA), (G1, 0.03149)):   # the firmware defaults
        assert _figures(nu, g1, g2, alpha)[0] > 1.3 * right[0], (g1, alpha)
    # the firmware's slower actuator model (62.5 ms for a 45 ms plant) makes the loop faster
    # than its model: ν − Ω̇_f drops although the parameter is wrong
    assert _figures(nu, G1, g2, 0.03149)[1] < right[1]
