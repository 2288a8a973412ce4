"""FlightSession's pure pieces: command admission, the state a failsafe forces, go-to checks."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.offboard.safety import Mode, SafetyConfig, SafetyState
from cfindi.offboard.session_steps import checked_goto, failsafe_state, refusal


def _ctrl(mode: Mode, reason: str = "") -> SimpleNamespace:
    return SimpleNamespace(safety=SafetyState(mode=mode, reason=reason, hold_pos=(0.0, 0.0, -0.5)))


def test_failsafe_state_follows_estop_and_controller_mode():
    assert failsafe_state(False, None) is None  # no loop yet, no e-stop: nothing forced
    assert failsafe_state(False, _ctrl(Mode.NOMINAL)) is None
    assert failsafe_state(True, None) == ("estop", "emergency stop: emergency stop requested",
                                          "emergency stop requested", True)
    state, text, why, stopped = failsafe_state(False, _ctrl(Mode.HOVER, "link lost"))
    assert (state, why, stopped) == ("failsafe", "link lost", False) and "hover" in text
    assert failsafe_state(False, _ctrl(Mode.LAND, "stale telemetry (400 ms)"))[3] is False
    assert failsafe_state(False, _ctrl(Mode.STOPPED, "geofence"))[::3] == ("failsafe", True)
    assert failsafe_state(False, _ctrl(Mode.ESTOP, "tilt 70 deg"))[:3:2] == ("estop",
                                                                             "tilt 70 deg")
    # an e-stop latched on the host wins over a controller that is still landing
    assert failsafe_state(True, _ctrl(Mode.LAND, "link lost"))[0::3] == ("estop", True)


def test_refusal_order():
    assert refusal(True, _ctrl(Mode.HOVER), need_ready=True, ready=True, started=True) \
        .startswith("emergency stop")
    assert "failsafe hover" in refusal(False, _ctrl(Mode.HOVER, "x"), need_ready=True,
                                       ready=True, started=True)
    assert refusal(False, None, need_ready=True, ready=False, started=False) == "not started"
    assert refusal(False, None, need_ready=False, ready=False, started=False) == ""


def test_checked_goto():
    cfg = SafetyConfig()
    p = checked_goto((0.2, -0.1, -0.5), 0.3, 1.0, cfg)
    assert isinstance(p, np.ndarray) and p.tolist() == [0.2, -0.1, -0.5]
    for args in [((np.nan, 0, -0.5), None, 1.0), ((0, 0, -0.5), np.inf, 1.0),
                 ((0, 0, -0.5), None, -1.0), ((0, 0), None, 1.0)]:
        with pytest.raises(ConfigError, match="finite"):
            checked_goto(*args, cfg)
    with pytest.raises(ConfigError, match="geofence"):
        checked_goto((50.0, 0.0, -0.5), None, 1.0, cfg)
