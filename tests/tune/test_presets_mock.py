"""The mock vehicle presets fly as their data says (real cflib over UDP)."""
from __future__ import annotations

import logging

import numpy as np
import pytest

from cfindi.logs import read_log
from cfindi.mission.runner import MissionRunner
from cfindi.mission.spec import mission_from_dict
from cfindi.mock import MockCrazyflie

logging.getLogger("cflib").setLevel(logging.CRITICAL)
MOTORS = ["motor.m1", "motor.m2", "motor.m3", "motor.m4"]


def _hover_pwm(vehicle: str, out) -> np.ndarray:
    mis = mission_from_dict({"mission": {"name": vehicle, "mode": "onboard", "log": MOTORS,
                                         "safety": {"stale_s": 0.45}},
                             "steps": [{"type": "arm"},
                                       {"type": "takeoff", "height": 0.4, "duration": 1.2,
                                        "hold": 2.0},
                                       {"type": "land", "duration": 1.2}]})
    with MockCrazyflie(port=0, speed="realtime", seed=7, vehicle=vehicle) as m:
        rep = MissionRunner(mis, uri=m.uri, out_dir=out).run()
    assert rep.status == "completed", rep.reason
    log = read_log(rep.log)
    ev = next(e for e in log.events() if e.get("kind") == "step" and "land" in e.get("title", ""))
    cols = []
    for n in MOTORS:
        t, v = log.series(n)
        cols.append(v[(t > ev["t"] - 1.5) & (t < ev["t"])])   # the last 1.5 s of hover
    k = min(len(c) for c in cols)
    return np.array([c[:k].mean() for c in cols])


def test_weak_motor_needs_more_pwm_on_m4(tmp_path):
    """M4 gives 80 % of the thrust at equal PWM: in hover the controller drives it harder.
    Thrust ~ V^2..V^3 of the PWM, so 1/0.8 thrust needs about 8-12 % more PWM."""
    weak = _hover_pwm("weak_motor", tmp_path / "w")
    nominal = _hover_pwm("cf21", tmp_path / "n")
    r_weak = weak[3] / weak[:3].mean()
    r_nom = nominal[3] / nominal[:3].mean()
    assert r_nom == pytest.approx(1.0, abs=0.03)
    assert r_weak > r_nom + 0.06
