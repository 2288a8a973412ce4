"""Swarm flights against real-time mocks sharing one world (cflib over UDP, one host)."""
from __future__ import annotations

from pathlib import Path

import json
import threading
import tomllib

import pytest

from cfindi.swarm import SwarmRunner, swarm_from_dict
from tests.mission.conftest import TEST_STALE_S

PAIR = str(Path(__file__).resolve().parents[2] / "missions" / "swarm" / "pair.toml")


def _head(**kw) -> dict:
    return {"name": "t", "mode": "offboard", "gains": "firmware_like", "min_separation": 0.3,
            "safety": {"stale_s": TEST_STALE_S}, **kw}


def _pair(steps: list[dict], **head) -> dict:
    return {"mission": _head(**head), "steps": steps, "vehicles": [
        {"name": "a", "uri": "udp://x:1", "start_ned": [0.0, -0.4, 0.0], "mode": "onboard"},
        {"name": "b", "uri": "udp://x:2", "start_ned": [0.0, 0.4, 0.0]}]}


@pytest.mark.realtime  # two real-time mocks flown by wall-time offboard/onboard loops
def test_pair_flies_the_example_mission(world_mocks, tmp_path):
    """The example (shortened): one onboard and one offboard vehicle take off together, fly the
    formation 0.5 m forward ("all reach before next"), b steps aside alone, both land; every
    criterion passes, one log per vehicle, the swarm report in JSON and Markdown."""
    data = tomllib.loads(open(PAIR, encoding="utf-8").read())
    data["mission"]["safety"] = {"stale_s": TEST_STALE_S}
    data["steps"][1].update(hold=1.0)  # shortened for CI: take-off settling checked elsewhere
    data["steps"][1].pop("criteria")
    data["steps"][3].update(duration=1.5, ramp=0.5)
    sm = swarm_from_dict(data, source=PAIR, base=Path(PAIR).parent)
    mocks = world_mocks(sm)
    run = SwarmRunner(sm, uris=[m.uri for m in mocks], out_dir=tmp_path)
    rep = run.run()
    assert rep.status == "completed" and rep.passed, rep.lines() + [
        line for r in rep.vehicles.values() for line in r.lines()]
    a, b = rep.vehicles["a"], rep.vehicles["b"]
    assert (a.mode, b.mode) == ("onboard", "offboard")
    for r in (a, b):
        assert r.log and (tmp_path / ("a" if r is a else "b")).is_dir()
    # synchronised: both start their land step together, after b's own sideways step
    la, lb = a.steps[-1], b.steps[-1]
    assert la.type == lb.type == "land" and abs(la.t_start - lb.t_start) < 0.3
    assert la.t_start >= b.steps[-2].t_end - 0.3
    # "all reach": a waited at its formation goto for b (a's goto ended when both were there)
    data = json.loads((tmp_path / "swarm_pair_swarm_report.json").read_text())
    assert data["passed"] and set(data["vehicles"]) == {"a", "b"}
    md = (tmp_path / "swarm_pair_swarm_report.md").read_text()
    assert "| a | onboard | completed | yes |" in md
    true_min = mocks[0].world.min_separation
    assert 0.5 < true_min.distance <= 0.8 + 1e-6  # b's 0.3 m step brought it to 1.1 m: 0.8 m start
    assert rep.closest_estimated_m == pytest.approx(true_min.distance, abs=0.06)


@pytest.mark.realtime  # the separation monitor judges wall-time telemetry of two real-time mocks
def test_separation_breach_puts_every_vehicle_into_failsafe(world_mocks, tmp_path):
    """Both fly to the same point: when the estimates come within 0.3 m, every vehicle hovers
    where it is and lands; the true separation never got much below the limit."""
    steps = [{"type": "arm"}, {"type": "takeoff", "height": 0.4, "duration": 1.0, "hold": 1.0},
             {"type": "goto", "pos_ned": [0.0, 0.0, -0.4], "duration": 4.0, "ramp": 2.0,
              "absolute": True},
             {"type": "land", "duration": 1.0}]
    sm = swarm_from_dict(_pair(steps, hold_s=1.0))
    mocks = world_mocks(sm)
    rep = SwarmRunner(sm, uris=[m.uri for m in mocks]).run()
    assert rep.status == "aborted" and "separation" in rep.reason, rep.lines()
    assert [e["kind"] for e in rep.events] == ["separation"]
    for r in rep.vehicles.values():
        modes = [e[1] for e in r.failsafe_events]
        assert modes[0] == "hover" and modes[-1] == "stopped", modes
        assert "separation" in r.failsafe_events[0][2]
    assert 0.15 < mocks[0].world.min_separation.distance < 0.3
    for m in mocks:
        assert m.read(lambda v: float(v.x[0, 2])) > -0.1  # on the ground


@pytest.mark.realtime  # link loss: wall-time failsafe
def test_link_loss_fails_safe_one_vehicle_holds_the_other_then_land_all(world_mocks, tmp_path):
    """b's link dies: b fails safe by itself, a holds its position; "land all" (cancel) during
    the hold lands a at once."""
    steps = [{"type": "arm"}, {"type": "takeoff", "height": 0.4, "duration": 1.0, "hold": 1.0},
             {"type": "hover", "duration": 6.0}, {"type": "land", "duration": 1.0}]
    sm = swarm_from_dict(_pair(steps, hold_s=20.0))
    mocks = world_mocks(sm)
    run = SwarmRunner(sm, uris=[m.uri for m in mocks])
    hovering, held = threading.Event(), threading.Event()

    def on(name, p):
        if name == "b" and p.kind == "start" and "hover" in p.title:
            hovering.set()
        if name == "a" and "holding" in getattr(p, "text", ""):
            held.set()

    run.progress.connect(on)
    t = threading.Thread(target=run.run, daemon=True)
    t.start()
    assert hovering.wait(20.0)
    mocks[1].go_silent(1.0)
    assert held.wait(5.0), "a was not held after b's link loss"
    z_a = mocks[0].read(lambda v: float(v.x[0, 2]))
    assert z_a < -0.3  # a is still up, holding
    run.cancel()  # land all
    t.join(30.0)
    rep = run.report
    a, b = rep.vehicles["a"], rep.vehicles["b"]
    assert "link lost" in b.reason and [e[1] for e in b.failsafe_events][-1] == "stopped"
    # a landed through its own cancel landing ("land all"), not a failsafe of its own (a late
    # link drop of a on a loaded host, after that landing began, was seen once at load 9.5)
    assert a.status == "cancelled", (a.status, a.reason)
    land = [s for s in a.steps if s.type == "land"]
    assert land and land[0].title == "land (cancel)"
    t0_a = run.members[0]._t0
    assert all(e[0] - t0_a >= land[0].t_start for e in a.failsafe_events), a.failsafe_events
    assert any("held" in n for n in rep.notes["a"])
    assert rep.events[0]["kind"] == "vehicle_failsafe" and rep.events[0]["vehicle"] == "b"
    assert a.duration_s < 20.0  # the cancel ended the 20 s hold
    for m in mocks:
        assert m.read(lambda v: float(v.x[0, 2])) > -0.1
