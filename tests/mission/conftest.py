"""Fixtures for flights against the in-process mock (real cflib, real UDP, ephemeral ports)."""
from __future__ import annotations

import logging

import pytest

from cfindi.mock import MockCrazyflie

logging.getLogger("cflib").setLevel(logging.CRITICAL)


@pytest.fixture
def mocks(mock_factory):
    """Real-time in-process mocks: ``mocks(seed=1, **kw)``."""
    def make(seed: int = 1, **kw) -> MockCrazyflie:
        return mock_factory(speed="realtime", seed=seed, **kw)

    return make


#: The in-process mocks share the interpreter (GIL) with the ground station, and CI shares 2 cores
#: with other suites: telemetry delivery gaps of 250+ ms were measured under load (load avg 5).
#: Tests therefore allow 0.45 s before the stale-telemetry failsafe (still < the firmware's 0.5 s
#: level-out); the default is 0.3 s.
TEST_STALE_S = 0.45


def short_demo(mode: str, **safety) -> dict:
    """The demo mission, shortened for tests: takeoff, hover, one x step, 5 g drop, land."""
    head = {"name": "short", "mode": mode, "gains": "firmware_like",
            "safety": {"stale_s": TEST_STALE_S, **safety}}
    return {"mission": head, "steps": [
        {"type": "arm"},
        # onboard, the firmware outer loop drops velocity feed-forward (v_ref = K_xi (p_ref - p),
        # K_xi = 1/s): a 0.33 m/s ramp lags ~0.3 m and needs ~1.4-1.5 s after the ramp to be
        # inside 5 cm (measured 2.92-3.00 s from the start, idle): 3.5 s as in the demo, checked
        # over the last 0.5 s of the step
        {"type": "takeoff", "height": 0.5, "duration": 1.5, "hold": 2.5,
         "criteria": {"settle": {"tol": 0.05, "within": 3.5}}},
        {"type": "hover", "duration": 1.5, "criteria": {"max_error": 0.05}},
        {"type": "steps", "targets": [[0.5, 0.0, -0.5]], "hold": 4.0,
         "criteria": {"settle": {"tol": 0.05, "within": 3.5}, "overshoot": 0.25}},
        {"type": "disturb", "action": "attach_mass", "mass": 0.005, "duration": 3.0,
         "criteria": {"max_deviation": 0.1}},
        {"type": "land", "duration": 1.5}]}


def hover_only(mode: str, hover_s: float = 6.0, **safety) -> dict:
    head = {"name": "hover", "mode": mode, "gains": "firmware_like",
            "safety": {"stale_s": TEST_STALE_S, **safety}}
    return {"mission": head, "steps": [
        {"type": "arm"}, {"type": "takeoff", "height": 0.5, "duration": 1.5, "hold": 1.0},
        {"type": "hover", "duration": hover_s}, {"type": "land", "duration": 1.5}]}
