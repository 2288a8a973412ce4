"""Swarm mission files, the step gate, the shared radio budget (pure, no vehicles)."""
from __future__ import annotations

from pathlib import Path

import threading

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.swarm import closest_pair, load_swarm_mission, swarm_from_dict
from cfindi.swarm.gate import StepGate
from cfindi.swarm.preflight import check_positions, radio_of, shared_budget

PAIR = str(Path(__file__).resolve().parents[2] / "missions" / "swarm" / "pair.toml")


def _swarm(**head) -> dict:
    return {"mission": {"name": "t", "mode": "offboard", **head},
            "vehicles": [{"name": "a", "uri": "udp://127.0.0.1:1", "start_ned": [0, -0.5, 0]},
                         {"name": "b", "uri": "udp://127.0.0.1:2", "start_ned": [0, 0.5, 0],
                          "mode": "onboard", "gains": "firmware_like"}],
            "steps": [{"type": "takeoff", "height": 0.5},
                      {"type": "goto", "pos_ned": [0.5, 0, -0.5], "duration": 2.0,
                       "wait_all": True, "criteria": {"max_error": 0.05},
                       "criteria_for": {"b": {"max_error": 0.2}}},
                      {"type": "goto", "pos_ned": [0.0, 0.0, -0.5], "duration": 2.0,
                       "vehicles": ["a"], "absolute": True},
                      {"type": "land"}]}


def test_formation_offsets_per_vehicle_steps_and_criteria():
    sm = swarm_from_dict(_swarm())
    a, b = sm.vehicles
    assert [s.type for s in a.mission.steps] == ["takeoff", "goto", "goto", "land"]
    assert [s.type for s in b.mission.steps] == ["takeoff", "goto", "land"]
    assert a.mission.steps[1].pos_ned == (0.5, -0.5, -0.5)  # centre + offset (start x, y)
    assert b.mission.steps[1].pos_ned == (0.5, 0.5, -0.5)
    assert a.mission.steps[2].pos_ned == (0.0, 0.0, -0.5)  # absolute
    assert a.mission.steps[1].criteria[0].limit == 0.05
    assert b.mission.steps[1].criteria[0].limit == 0.2
    assert (a.mission.mode, b.mission.mode) == ("offboard", "onboard")
    assert b.mission.gains == "firmware_like"
    assert [p.index for p in b.plan] == [0, 1, 3] and b.plan[1].wait_all and b.plan[0].sync
    assert a.plan[2].participants == ("a",)


@pytest.mark.parametrize("change, msg", [
    (lambda d: d.pop("vehicles"), r"no \[\[vehicles\]\]"),
    (lambda d: d["vehicles"][1].update(start_ned=[0, -0.4, 0]), "closer than min_separation"),
    (lambda d: d["vehicles"][1].update(uri="udp://127.0.0.1:1"), "unique"),
    (lambda d: d["vehicles"][0].update(colour="red"), "unknown key"),
    (lambda d: d["steps"][1].update(vehicles=["c"]), "vehicles"),
    (lambda d: d["steps"][1].update(pos_ned=[0.5, 1.8, -0.5]), "geofence"),  # b: 2.3 m
    (lambda d: d["mission"].update(min_separation=0), "min_separation"),
    (lambda d: d["vehicles"][0].update(mode="manual"), "mode"),
])
def test_bad_swarm_files_are_refused(change, msg):
    d = _swarm()
    change(d)
    with pytest.raises(ConfigError, match=msg):
        swarm_from_dict(d)


def test_example_file_loads():
    sm = load_swarm_mission(PAIR)
    assert sm.names() == ["a", "b"] and sm.min_separation == 0.3


def test_gate_waits_for_participants_and_not_for_those_who_left():
    g = StepGate()
    got: list[bool] = []
    t = threading.Thread(target=lambda: got.append(g.wait(1, "a", ("a", "b", "c"),
                                                          abort=lambda: False, timeout=5.0)))
    t.start()
    g.wait(1, "b", ("a", "b", "c"), abort=lambda: False, timeout=0.01)  # b arrives (c missing)
    assert not got
    g.leave("c")  # c failed safe: nobody waits for it
    t.join(5.0)
    assert got == [True]
    assert g.wait(2, "a", ("a", "b"), abort=lambda: True) is False


def test_vehicles_on_one_radio_share_its_budget():
    per = {"downlink_packets_per_s": 210.0, "uplink_packets_per_s": 110.0}
    sb = shared_budget({"a": ("radio://0/80/2M/E7E7E7E701", per),
                        "b": ("radio://0/80/2M/E7E7E7E702", per),
                        "c": ("radio://1/90/2M/E7E7E7E703", per)})
    assert radio_of("radio://0/80/2M/E7E7E7E701") == "radio://0"
    r0 = sb.links["radio://0"]
    assert r0["vehicles"] == ["a", "b"] and r0["downlink_packets_per_s"] == 420.0 and r0["ok"]
    three = shared_budget({n: (f"radio://0/80/2M/E7E7E7E70{i}", per) for i, n in enumerate("abc")})
    line = three.lines()[0]
    assert not three.ok and "OVER BUDGET" in line and "shared by a, b, c" in line
    assert "exchanges 630 of 500/s (167/s per vehicle)" in line
    # the uplink counts too: every exchange is one vehicle's packet and ack
    up = {"downlink_packets_per_s": 100.0, "uplink_packets_per_s": 300.0}
    two = shared_budget({n: (f"radio://0/80/2M/E7E7E7E70{i}", up) for i, n in enumerate("ab")})
    r = two.links["radio://0"]
    assert r["downlink_packets_per_s"] == 200.0 and r["exchanges_per_s"] == 600.0
    assert not two.ok and "OVER BUDGET" in two.lines()[0]
    solo = shared_budget({"a": ("udp://127.0.0.1:1", up)})  # a mock: a link of its own
    assert solo.ok and "exchanges" not in solo.lines()[0]


def test_preflight_positions_and_closest_pair():
    est = {"a": np.array([0.0, -0.5, 0.0]), "b": np.array([0.05, 0.5, 0.0])}
    assert check_positions(est, {"a": (0, -0.5, 0), "b": (0, 0.5, 0)}, 0.3, 0.3) == []
    bad = check_positions(est, {"a": (0, -0.5, 0), "b": (0, -0.2, 0)}, 0.3, 1.5)
    assert any("from its start" in b for b in bad) and any("apart" in b for b in bad)
    d, a, b = closest_pair({**est, "c": np.array([0.0, 0.4, 0.0])})
    assert (a, b) == ("b", "c") and d == pytest.approx(np.hypot(0.05, 0.1))


def test_status_board_before_the_flight_and_one_vehicle_commands():
    """Nothing connected yet: every vehicle "waiting" with no position; the swarm's own
    messages are collected; per-vehicle commands name only the swarm's vehicles."""
    from cfindi.swarm import SwarmRunner
    from cfindi.swarm.live import StatusBoard

    run = SwarmRunner(load_swarm_mission(PAIR))
    board = StatusBoard(run)
    run.progress.emit("swarm", "connecting 2 vehicle(s)")
    snap = board.snapshot()
    assert [(s.name, s.phase, s.mode, s.pos_ned) for s in snap] == [
        ("a", "waiting", "", None), ("b", "waiting", "", None)]
    assert board.swarm_lines == ["connecting 2 vehicle(s)"]
    with pytest.raises(ConfigError, match="no vehicle 'zz'"):
        run.land("zz")
    with pytest.raises(ConfigError, match="no vehicle 'zz'"):
        run.emergency_stop("zz")
    run.land("b")  # before its flight: remembered, its runner is cancelled when created
    assert run.landing == {"b"}
