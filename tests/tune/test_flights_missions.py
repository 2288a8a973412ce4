"""The tune's missions per mode (cfindi.tune.flights._mission): the validation's heading steps
are flown onboard and dropped offboard (the firmware INDI ignores the yaw of attitude setpoints,
so the mission loader refuses an offboard heading: the offboard baseline was refused before)."""
from __future__ import annotations

from types import SimpleNamespace

from cfindi.tune.flights import _mission
from cfindi.tune.pipeline import TuneOptions


def _run(mode: str) -> SimpleNamespace:
    opts = TuneOptions(uri="udp://127.0.0.1:19850", mode=mode)
    return SimpleNamespace(opts=opts, data=lambda stage: {"mock": True})


def test_validation_heading_steps_onboard_only():
    on = _mission(_run("onboard"), TuneOptions(uri="udp://x").validation)
    yaws = [s.yaw for s in on.steps if s.type == "goto"]
    assert yaws == [0.5, 0.0]                          # the shipped mission's two yaw steps
    off = _mission(_run("offboard"), TuneOptions(uri="udp://x").validation)
    assert off.mode == "offboard"
    assert [s.type for s in off.steps if s.type == "goto"] == []
    assert [s.type for s in off.steps] == [s.type for s in on.steps if s.type != "goto"]
