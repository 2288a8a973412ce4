"""The safety config's ``speed_max`` limits how fast a ramp moves the reference (both modes,
lockstep flights through real cflib): a mission asking for a faster ramp is flown at
``speed_max`` and says so; the vehicle's peak ground speed stays near the limit."""
from __future__ import annotations

import numpy as np
import pytest

from cfindi.mission import MissionRunner, mission_from_dict

from .conftest import TEST_STALE_S


def _mission(mode: str, speed_max: float) -> dict:
    head = {"name": "fast", "mode": mode, "gains": "firmware_like",
            "safety": {"stale_s": TEST_STALE_S, "speed_max": speed_max}}
    return {"mission": head, "steps": [
        {"type": "arm"}, {"type": "takeoff", "height": 0.5, "duration": 1.5, "hold": 0.5},
        # 1.2 m in 0.4 s asked: 3 m/s
        {"type": "goto", "pos_ned": [1.2, 0.0, -0.5], "duration": 1.0, "ramp": 0.4},
        {"type": "hover", "duration": 2.5}, {"type": "land", "duration": 1.5}]}


def _peak_speed(runner) -> float:
    a = runner.flight.recorder.arrays()
    keep = np.r_[True, np.diff(a["t_cf"]) > 0.005]  # one row per vehicle sample
    vel = np.diff(a["truth"][keep, :2], axis=0) / np.diff(a["t_cf"][keep])[:, None]
    return float(np.max(np.linalg.norm(vel, axis=1)))


@pytest.mark.parametrize("mode", ["offboard", "onboard"])
def test_a_ramp_faster_than_speed_max_is_flown_at_speed_max(lockstep_pair, tmp_path, mode):
    m, clk = lockstep_pair()
    lines: list[str] = []
    runner = MissionRunner(mission_from_dict(_mission(mode, 0.8)), uri=m.uri,
                           out_dir=tmp_path, clock=clk)
    runner.progress.connect(lambda p: lines.append(p.text) if p.kind == "info" else None)
    rep = runner.run()
    assert rep.status == "completed", (rep.status, rep.reason)
    peak = _peak_speed(runner)
    print(f"{mode}: peak ground speed {peak:.3f} m/s (speed_max 0.8; 3 m/s asked)")
    assert 0.6 < peak < 0.8 * 1.05  # measured 0.67 both modes; 1.01 without the limit
    assert any("ramp slowed to 1.50 s" in t and "speed_max = 0.8 m/s" in t for t in lines), lines
    x_end = runner.flight.recorder.arrays()["truth"][-1, 0]
    assert x_end == pytest.approx(1.2, abs=0.1)  # it still got there
