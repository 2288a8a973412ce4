"""MissionRunner takes an offboard gain OBJECT as well as a set name: an edited set is flown
(the outer loop really uses it, the report and the log say so); a set outside the safe ranges
is refused before anything is sent."""
from __future__ import annotations

import json

from cfindi.control.gains import edit_outer_gains, load_gains
from cfindi.mission import MissionRunner, mission_from_dict

from .conftest import hover_only


def test_runner_flies_an_edited_gain_object(lockstep_pair, tmp_path):
    g = edit_outer_gains(load_gains("firmware_like"), {"k_xi.n": 1.2, "k_xi.e": 1.2})
    short = hover_only("offboard", 0.5)
    short["steps"][1].update(duration=1.0, hold=0.2)
    short["steps"][-1]["duration"] = 1.0
    m, clk = lockstep_pair()
    runner = MissionRunner(mission_from_dict(short), uri=m.uri, gains=g, out_dir=tmp_path,
                           clock=clk)
    rep = runner.run()
    assert rep.status == "completed", rep.reason
    assert runner.flight.ctrl.outer.gains.k_xi == (1.2, 1.2, 1.0)  # the loop flew these gains
    assert runner.flight.ctrl.outer.gains.outer_rate_hz == 100.0
    assert rep.gains.startswith("firmware_like (edited: k_xi.n, k_xi.e): k_xi=1.2/1.2/1 1/s")
    sidecar = json.loads((tmp_path / "hover_offboard.json").read_text())
    assert sidecar["controller"]["gains"] == rep.gains


def test_runner_refuses_gains_outside_the_safe_ranges(mocks, tmp_path):
    m = mocks()
    bad = load_gains("thesis").with_(k_v=(20.0, 1.5, 1.5))
    rep = MissionRunner(mission_from_dict(hover_only("offboard", 1.0)), uri=m.uri, gains=bad,
                        out_dir=tmp_path).run()
    assert rep.status == "refused" and "k_v.n = 20" in rep.reason
    assert not rep.steps  # nothing flown
    assert not list(tmp_path.glob("*.csv"))  # refused before the flight log was opened
    assert m.read(lambda v: list(v.pwm)) == [0, 0, 0, 0]  # the motors never ran
