"""Filter banks in one flat state array, as the controllers keep them: each channel's 4-float
history at its own offset j, stepped and reset without touching its neighbours."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from cfindi.control import filters as F

TS = 1.0 / 500.0
OFFSETS = (1, 5, 11)  # among them bits 0 and 1 are set, so j+1..j+3 differ from j|k and j^k
SENTINEL = -777.0


def _bank() -> np.ndarray:
    return np.full(OFFSETS[-1] + F.N_HIST + 2, SENTINEL)


def _signals(n: int) -> np.ndarray:
    t = np.arange(n) * TS
    return np.stack([np.ones(n), np.sin(2 * math.pi * 7.0 * t), np.sign(np.sin(2 * math.pi * 3.0 * t))],
                    axis=1)


def test_channels_at_their_offsets_equal_independent_lfilters() -> None:
    c = F.lowpass2_coeffs(2 * math.pi * 12.0, 0.6, TS)
    h = _bank()
    for j in OFFSETS:
        h[j:j + F.N_HIST] = 0.0
    x = _signals(300)
    y = np.empty_like(x)
    for n in range(x.shape[0]):
        for i, j in enumerate(OFFSETS):
            y[n, i] = F.biquad_step(c, h, j, x[n, i])
    b, a = F.lowpass2_tf(c)
    np.testing.assert_allclose(y, signal.lfilter(b, a, x, axis=0), rtol=1e-12, atol=1e-13)
    # the slots outside the three histories were never written
    used = np.zeros(h.shape, bool)
    for j in OFFSETS:
        used[j:j + F.N_HIST] = True
    assert np.all(h[~used] == SENTINEL)
    # each history holds the channel's own last two inputs and outputs
    for i, j in enumerate(OFFSETS):
        np.testing.assert_array_equal(h[j:j + F.N_HIST], [x[-1, i], x[-2, i], y[-1, i], y[-2, i]])


@pytest.mark.parametrize("j", OFFSETS)
def test_reset_puts_one_channel_in_steady_state(j: int) -> None:
    c = F.butterworth2_fw_coeffs(8.0, TS)
    h = _bank()
    F.biquad_reset(h, j, 0.25)  # e.g. the attitude filters started at the current angle [rad]
    np.testing.assert_array_equal(h[j:j + F.N_HIST], [0.25] * F.N_HIST)
    outside = np.delete(h, np.arange(j, j + F.N_HIST))
    assert np.all(outside == SENTINEL)
    # unit DC gain: a constant input equal to the reset value stays there (no start-up transient)
    out = [F.biquad_step(c, h, j, 0.25) for _ in range(50)]
    np.testing.assert_allclose(out, 0.25, rtol=1e-12)


def test_layout_constants_match_the_designers() -> None:
    # N_COEF / N_HIST are what callers allocate flat coefficient and state arrays with
    for c in (F.lowpass2_coeffs(50.0, 0.55, TS), F.butterworth2_fw_coeffs(8.0, TS)):
        assert c.shape == (F.N_COEF,)
    assert F.N_HIST == 4  # [x[k-1], x[k-2], y[k-1], y[k-2]]: a second-order DF-I history
