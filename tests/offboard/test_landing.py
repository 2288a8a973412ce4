"""The one landing of missions and interactive sessions (cfindi.offboard.landing), with an
injected clock and position: ramp down, wait until down (or the extra time), motors off, done."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from cfindi.offboard.landing import IDLE_S, LAND_ALT_DONE, LAND_EXTRA_S, begin_landing
from cfindi.offboard.reference import ReferenceTrack


def _landing(pos):
    ref = ReferenceTrack((0.3, -0.2, -0.5))
    ctrl = SimpleNamespace(ground_idle=False)
    landing = begin_landing(ref, 0.0, 2.0, 10.0, pos, ctrl)
    return ref, ctrl, landing


def test_ramps_down_from_the_target_and_stops_the_motors_once_down():
    z = [-0.5]
    ref, ctrl, landing = _landing(lambda: np.array([0.3, -0.2, z[0]]))
    assert landing.ground == (0.3, -0.2, 0.0)
    assert ref.at(11.0)[0][2] == pytest.approx(-0.25)  # half-way down the 2 s ramp
    assert landing(11.9) is None and not ctrl.ground_idle
    assert landing(12.1) is None and not ctrl.ground_idle  # ramp over, still 0.5 m up
    z[0] = -(LAND_ALT_DONE / 2)
    assert landing(12.2) is None and ctrl.ground_idle  # down: motors off ...
    assert landing(12.2 + IDLE_S) is True  # ... and done IDLE_S later


def test_unknown_or_high_altitude_waits_the_extra_time_then_stops():
    _ref, ctrl, landing = _landing(lambda: None)
    assert landing(12.0 + LAND_EXTRA_S - 0.01) is None and not ctrl.ground_idle
    assert landing(12.0 + LAND_EXTRA_S) is None and ctrl.ground_idle
    assert landing(12.0 + LAND_EXTRA_S + IDLE_S) is True


def test_motors_off_early_when_a_failsafe_takes_over():
    _ref, ctrl, landing = _landing(lambda: np.array([0.0, 0.0, -0.4]))
    landing.motors_off(10.5)
    assert ctrl.ground_idle and landing(11.0) is None  # the ramp time still runs
    assert landing(12.0) is True  # motors off for longer than IDLE_S by then
