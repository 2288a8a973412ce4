"""Predictive geofence against the mock through real cflib (issue 13 item 1): a faulty reference
drives the vehicle at a given speed towards the fence; the fence acts on the stopping point
and the onboard position loop brakes, so the vehicle stops within 0.1 m past the fence, for
approach speeds up to the safety limit ``speed_max``, in several directions, in both modes.
The flights run in lockstep (docs/lockstep.md): the verdict does not depend on the machine's
load, and they run faster than real time."""
from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np
import pytest

from cfindi.mission import MissionRunner, mission_from_dict

from .conftest import TEST_STALE_S

FENCE = 1.5  #: half-width of the fence in x and y [m]
START = -1.3  #: start of the run-up along the approach direction [m]
OVERSHOOT_MAX = 0.1  #: allowed distance past the fence [m] (issue 13)


def _mission(mode: str, start: np.ndarray) -> dict:
    head = {"name": "fence", "mode": mode, "gains": "firmware_like",
            "safety": {"stale_s": TEST_STALE_S, "fence_min": [-FENCE, -FENCE, -1.5],
                       "fence_max": [FENCE, FENCE, 0.5]}}
    return {"mission": head, "steps": [
        {"type": "arm"}, {"type": "takeoff", "height": 0.5, "duration": 1.5, "hold": 0.5},
        {"type": "goto", "pos_ned": [float(start[0]), float(start[1]), -0.5], "duration": 3.0,
         "ramp": 1.5},
        {"type": "hover", "duration": 12.0}, {"type": "land", "duration": 1.5}]}


def fly_at_the_fence(lockstep_pair, tmp_path, mode: str, direction: tuple[float, float],
                     speed: float | None) -> dict:
    """Hover at ``START`` along ``direction``, then the faulty reference: a ramp at ``speed``
    [m/s] to 1.5 m beyond the fence, or (``speed`` None) a step to 5 cm inside the fence, which
    the vehicle approaches as fast as its controller flies. Returns the report, how far past
    the fence the vehicle got (truth, < 0: it stayed inside) and its peak ground speed."""
    d = np.array([*direction, 0.0])
    start = START * d / np.abs(d).max()
    m, clk = lockstep_pair()
    runner = MissionRunner(mission_from_dict(_mission(mode, start)), uri=m.uri, out_dir=tmp_path,
                           clock=clk)
    hovering = threading.Event()
    runner.progress.connect(lambda p: hovering.set() if p.kind == "start" and "hover" in p.title
                            else None)
    runner.start()
    assert hovering.wait(60.0), "the mission did not reach its hover step"
    beyond = 1.5 if speed is not None else -0.05
    target = np.sign(d) * (FENCE + beyond)
    target[2] = -0.5
    now = runner.clock()
    ramp = 0.0 if speed is None else float(np.linalg.norm(target - start)) / speed
    runner.flight.reference.ramp_to(tuple(target), ramp, now)
    rep = runner.join(120.0)
    a = runner.flight.recorder.arrays()
    sel = a["t_host"] >= now
    truth, t_cf = a["truth"][sel], a["t_cf"][sel]
    past = float(np.max(np.abs(truth[:, :2]) - FENCE))  # > 0: outside on some axis
    keep = np.r_[True, np.diff(t_cf) > 0.005]  # one row per vehicle sample
    vel = np.diff(truth[keep, :2], axis=0) / np.diff(t_cf[keep])[:, None]
    return {"report": rep, "past_fence_m": past,
            "peak_speed": float(np.max(np.linalg.norm(vel, axis=1))) if len(vel) else 0.0}


def _check(out: dict) -> None:
    rep = out["report"]
    print(f"peak {out['peak_speed']:.2f} m/s, past the fence {out['past_fence_m']:+.3f} m "
          f"({rep.status}: {rep.reason})")
    assert out["past_fence_m"] < OVERSHOOT_MAX, out


@pytest.mark.parametrize("mode,direction,speed", [
    ("offboard", (1.0, 0.0), 0.5), ("offboard", (0.0, -1.0), 1.0),
    ("onboard", (1.0, 0.0), 1.0), ("onboard", (-1.0, 1.0), 0.7),
])
def test_faulty_reference_leaving_the_fence_stops_the_vehicle_inside(lockstep_pair, tmp_path,
                                                                     mode, direction, speed):
    """Regression: a reference leaving the fence flew the vehicle 0.65 m past it (x reached
    1.05 m with a 0.4 m fence) before the failsafe held where the vehicle then was."""
    out = fly_at_the_fence(lockstep_pair, tmp_path, mode, direction, speed)
    _check(out)
    rep = out["report"]
    assert rep.status == "aborted" and "geofence" in rep.reason, (rep.status, rep.reason)
    modes = [e[1] for e in rep.failsafe_events]
    assert modes[:1] == ["hover"] and modes[-1] == "stopped", modes
    assert out["peak_speed"] > 0.8 * speed  # the approach really was at that speed


@pytest.mark.parametrize("mode,direction", [("offboard", (1.0, 0.0)), ("onboard", (-1.0, 1.0))])
def test_stopping_point_alone_brakes_in_time_at_the_speed_limit(lockstep_pair, tmp_path,
                                                                monkeypatch, mode, direction):
    """The stopping-point prediction by itself (the reference check, which acts first on a
    ramp, switched off here) at the design speed ``speed_max`` = 1 m/s: the onboard position
    loop brakes from the predicted stop and the vehicle stays within 0.1 m past the fence."""
    from cfindi.offboard import safety as S

    full = S._nominal_reason
    monkeypatch.setattr(S, "_nominal_reason",
                        lambda inp, pos, cfg: full(replace(inp, ref=None), pos, cfg))
    out = fly_at_the_fence(lockstep_pair, tmp_path, mode, direction, S.SafetyConfig().speed_max)
    _check(out)
    assert "predicted stop" in out["report"].reason
    assert out["peak_speed"] > 0.9


@pytest.mark.parametrize("mode,direction", [("offboard", (1.0, 1.0)), ("onboard", (0.0, 1.0))])
def test_fast_step_to_just_inside_the_fence_does_not_cross_it(lockstep_pair, tmp_path, mode,
                                                              direction):
    """A 2.75 m step to 5 cm inside the fence (peak speeds 1.3-1.9 m/s): the vehicle's own
    loop or, if its stop is predicted outside, the failsafe keeps it within 0.1 m."""
    _check(fly_at_the_fence(lockstep_pair, tmp_path, mode, direction, None))
