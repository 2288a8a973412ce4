"""Identification manoeuvres: layout, safe limits, zero-net thrust pattern."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.control.base import MODE_ATTITUDE, N_REF, R_MODE, R_PITCH, R_ROLL, R_THRUST, R_YAW
from cfindi.errors import ConfigError
from cfindi.ident.manoeuvres import Manoeuvre, Segment, identification_manoeuvre


def test_default_manoeuvre_layout_and_limits():
    hover = 0.029 * 9.81
    m = identification_manoeuvre(hover, max_thrust=0.48)
    t = np.arange(0.0, m.duration, 0.002)
    r = m.reference(t)
    assert r.shape == (t.size, N_REF) and np.all(r[:, R_MODE] == MODE_ATTITUDE)
    assert np.max(np.abs(r[:, [R_ROLL, R_PITCH]])) <= np.radians(6.0) + 1e-12
    assert np.max(np.abs(r[:, R_YAW])) <= np.radians(10.0) + 1e-12
    assert np.all(r[:, R_THRUST] <= 1.1 * hover + 1e-12)
    assert np.all(r[:, R_THRUST] >= 0.9 * hover - 1e-12)
    seg = [e for e in m.events() if e["segment"] == "thrust_steps"][0]
    ts = seg["t"] + 0.001 + 0.002 * np.arange(int(round(seg["duration"] / 0.002)))  # mid-samples
    dT = m.reference(ts)[:, R_THRUST] - hover          # [N]; step 0.1 hover, hold 0.4 s
    v = np.cumsum(dT) * 0.002                          # velocity x mass
    one_hold = 0.1 * hover * 0.4
    assert abs(v[-1]) < 0.01 * one_hold                # no net vertical velocity
    assert abs(np.sum(v) * 0.002) < 0.05 * one_hold * 0.4   # and no net displacement
    kinds = [e["segment"] for e in m.events()]
    assert {"doublet", "chirp", "thrust_steps", "hover"} <= set(kinds)


@pytest.mark.parametrize("seg, match", [
    (Segment("doublet", 1.0, "roll", np.radians(20.0)), "exceeds the safe limit"),
    (Segment("doublet", 1.0, "yaw", np.radians(45.0)), "exceeds the safe limit"),
    (Segment("thrust_steps", 1.0, amplitude=0.5), "safe limits"),
    (Segment("doublet", 1.0, "heave", 0.1), "needs axis"),
    (Segment("spin", 1.0), "unknown manoeuvre segment"),
])
def test_unsafe_or_malformed_segments_are_refused(seg, match):
    with pytest.raises(ConfigError, match=match):
        Manoeuvre(0.28, [seg])
