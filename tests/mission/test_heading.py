"""Heading is a real command (issue 13 item 3), against the mock through real cflib: onboard,
90 deg heading steps settle within 5 deg in 3 s; a failsafe holds the heading the vehicle had
(it used to force heading 0); offboard, a heading other than 0 is refused (the firmware INDI
discards the yaw of attitude setpoints)."""
from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.mission import MissionRunner, mission_from_dict

from .conftest import TEST_STALE_S

SETTLE_S, TOL = 3.0, math.radians(5.0)
HOLD_S = 4.0  #: each heading step is held this long [s]


def _yaw(q) -> float:
    """Heading [rad NED] of the mock's true attitude quaternion [x, y, z, w] (body FRD -> NED)."""
    qx, qy, qz, qw = (float(v) for v in q)
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def _mission(mode: str, yaws: list[float]) -> dict:
    steps = [{"type": "arm"}, {"type": "takeoff", "height": 0.5, "duration": 1.5, "hold": 1.0}]
    steps += [{"type": "goto", "pos_ned": [0.0, 0.0, -0.5], "yaw": y, "duration": HOLD_S}
              for y in yaws]
    steps += [{"type": "hover", "duration": 8.0}, {"type": "land", "duration": 1.5}]
    return {"mission": {"name": "heading", "mode": mode, "gains": "firmware_like",
                        "safety": {"stale_s": TEST_STALE_S}}, "steps": steps}


def test_onboard_heading_steps_settle_and_a_failsafe_keeps_the_heading(lockstep_pair, tmp_path):
    """In lockstep (sim time): the sampler is a clock participant, so it reads the true heading
    every 20 ms of sim time and cuts the telemetry 0.5 s into the hover step at a defined
    instant; the flight is a function of the seed."""
    m, clk = lockstep_pair(seed=1)
    yaws = [math.pi / 2, 0.0, math.pi / 2]
    runner = MissionRunner(mission_from_dict(_mission("onboard", yaws)), uri=m.uri,
                           out_dir=tmp_path, clock=clk)
    starts: list[float] = []
    hover_start: list[float] = []

    def on_progress(p) -> None:
        if p.kind == "start" and "goto" in p.title:
            starts.append(clk())
        if p.kind == "start" and "hover" in p.title:
            hover_start.append(clk())

    runner.progress.connect(on_progress)
    trace: list[tuple[float, float]] = []
    done = threading.Event()
    t_fault: list[float] = []

    def sample() -> None:  # the vehicle's true heading every 20 ms of sim time
        clk.participate()
        while not done.is_set():
            trace.append((clk(), m.read(lambda v: _yaw(v.x[0, 6:10]))))
            if hover_start and not t_fault and clk() >= hover_start[0] + 0.5:
                t_fault.append(clk())
                for conf in runner.flight.ctrl.stream._configs:  # the log stops: stale -> failsafe
                    conf.stop()
            clk.sleep(0.02)

    sampler = threading.Thread(target=sample, daemon=True)
    runner.start()
    sampler.start()
    try:
        rep = runner.join(120.0)
    finally:
        done.set()
        sampler.join(5.0)
    assert t_fault, "the mission did not reach its hover step"
    t, yaw = np.array(trace).T
    assert len(starts) == 3
    for t0, target in zip(starts, yaws):  # each 90 deg step: within 5 deg from 3 s on
        sel = (t >= t0 + SETTLE_S) & (t < t0 + HOLD_S)
        err = np.abs(np.angle(np.exp(1j * (yaw[sel] - target))))
        assert len(err) >= 45 and err.max() < TOL, (math.degrees(target), np.degrees(err.max()))
    assert rep.status == "aborted" and "stale" in rep.reason, (rep.status, rep.reason)
    # HOVER and LAND hold the heading it had (the old failsafe turned it back to 0)
    sel = t >= t_fault[0]
    err = np.abs(np.angle(np.exp(1j * (yaw[sel] - math.pi / 2))))
    assert len(err) > 20 and err.max() < TOL, np.degrees(err.max())


def test_offboard_heading_is_refused_with_the_reason():
    with pytest.raises(ConfigError, match="needs onboard mode"):
        mission_from_dict(_mission("offboard", [math.pi / 2]))
    onboard = mission_from_dict(_mission("onboard", [math.pi / 2]))
    with pytest.raises(ConfigError, match="needs onboard mode"):
        onboard.with_mode("offboard")
    assert mission_from_dict(_mission("offboard", [0.0])).mode == "offboard"
