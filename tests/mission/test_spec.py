"""Mission files: valid ones parse; every kind of error is refused with a clear message."""
from __future__ import annotations

import glob
import math
from pathlib import Path

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.mission.criteria import Criterion, evaluate, parse_criteria
from cfindi.mission.spec import load_mission, mission_from_dict

ROOT = Path(__file__).resolve().parents[2]


def base(**over):
    d = {"mission": {"name": "t", "mode": "offboard"},
         "steps": [{"type": "arm"}, {"type": "takeoff", "height": 0.5},
                   {"type": "goto", "pos_ned": [0.5, 0, -0.5], "duration": 4,
                    "criteria": {"settle": {"tol": 0.05, "within": 3.0}}},
                   {"type": "land"}]}
    d.update(over)
    return d


def test_valid_mission_parses_with_defaults():
    m = mission_from_dict(base())
    assert [s.type for s in m.steps] == ["arm", "takeoff", "goto", "land"]
    assert m.steps[1].duration == 2.0 and m.steps[2].pos_ned == (0.5, 0.0, -0.5)
    assert m.steps[2].criteria[0] == Criterion("settle", 0.05, 3.0, "xyz")
    assert m.with_mode("onboard").mode == "onboard"


@pytest.mark.parametrize("mutate, msg", [
    (lambda d: d["steps"][2].update(pos_ned=[0.5, 0]), r"\[x, y, z\]"),
    (lambda d: d["steps"][2].update(pos_ned=[0.5, 0, float("nan")]), "finite"),
    (lambda d: d["steps"][2].update(pos_ned=[9.0, 0, -0.5]), "geofence"),
    (lambda d: d["steps"][2].update(speed=3), "unknown field"),
    (lambda d: d["steps"][2].pop("duration"), "missing required field 'duration'"),
    (lambda d: d["steps"][1].update(type="fly"), "unknown or missing type"),
    (lambda d: d["steps"].pop(1), "needs the vehicle airborne"),
    (lambda d: d["steps"].pop(3), "ends airborne"),
    (lambda d: d["steps"][2].update(criteria={"settle": {"tol": 0.05}}), "within"),
    (lambda d: d["steps"][2].update(criteria={"fast": 1}), "unknown criterion"),
    (lambda d: d["steps"][2].update(duration=3.0), "cannot be evaluated"),
    (lambda d: d["mission"].update(mode="warp"), "mode"),
    (lambda d: d["mission"].update(params="does-not-exist.toml"), "not found"),
    (lambda d: d["mission"].update(safety={"fence_min": [1, 1, 1], "fence_max": [0, 0, 0]}), "geofence"),
    (lambda d: d["steps"].insert(3, {"type": "disturb", "action": "attach_mass", "mass": 0.5,
                                     "duration": 2}), "mass"),
])
def test_errors_are_refused(mutate, msg):
    d = base()
    mutate(d)
    with pytest.raises(ConfigError, match=msg):
        mission_from_dict(d, base=ROOT)


def test_bad_toml_names_the_file(tmp_path):
    p = tmp_path / "m.toml"
    p.write_text("[mission\nname=")
    with pytest.raises(ConfigError, match="m.toml"):
        load_mission(p)


def test_shipped_mission_examples_are_valid():
    files = sorted(glob.glob(str(ROOT / "missions" / "*.toml")))
    assert files, "missions/*.toml examples missing"
    for f in files:
        load_mission(f)


def test_settle_criterion_on_a_first_order_step():
    t = np.arange(0, 5, 0.01)
    tau = 0.5
    x = 0.5 * (1 - np.exp(-t / tau))
    pos = np.c_[x, 0 * t, -0.5 + 0 * t]
    target = np.tile([0.5, 0, -0.5], (len(t), 1))
    # |e| = 0.5 exp(-t/tau) <= 0.05 after tau*ln(10) = 1.15 s
    c_ok, c_bad = parse_criteria({"settle": {"tol": 0.05, "within": 1.3}}, "w")[0], \
        Criterion("settle", 0.05, 1.0)
    r = evaluate(c_ok, t, pos, target)
    assert r.passed and "settling time 1.1" in r.detail
    assert not evaluate(c_bad, t, pos, target).passed
    ov = evaluate(Criterion("overshoot", 0.01), t, pos, target, start=np.array([0, 0, -0.5]))
    assert ov.passed and ov.value == 0.0


def test_overshoot_and_rms():
    t = np.arange(0, 4, 0.01)
    x = 1 - np.exp(-t) * np.cos(3 * t)  # overshoots
    pos = np.c_[x, 0 * t, 0 * t]
    target = np.tile([1.0, 0, 0], (len(t), 1))
    r = evaluate(Criterion("overshoot", 0.2), t, pos, target, start=np.zeros(3))
    peak = (x.max() - 1.0)
    assert r.value == pytest.approx(peak) and r.passed == (peak <= 0.2)
    rms = evaluate(Criterion("rms_error", 1.0), t, pos, target)
    assert rms.value == pytest.approx(math.sqrt(np.mean((x - 1) ** 2)))


def test_missing_telemetry_fails_the_criterion():
    t = np.arange(0, 1, 0.1)
    r = evaluate(Criterion("max_error", 0.1), t, np.full((10, 3), np.nan), np.zeros((10, 3)))
    assert not r.passed and "no telemetry" in r.detail


def test_packaged_demo_mission_is_the_shipped_file():
    from importlib import resources

    pkg = resources.files("cfindi.mission").joinpath("data/demo.toml")  # checkout or installed
    assert pkg.read_text() == (ROOT / "missions" / "demo.toml").read_text()
    from cfindi.cli.cmd_demo import load_demo_mission

    m = load_demo_mission()
    assert [s.type for s in m.steps][:3] == ["arm", "takeoff", "hover"] and m.needs_sim


def test_packaged_tune_missions_are_the_shipped_files():
    from importlib import resources

    from cfindi.tune.pipeline import TuneOptions

    for name in ("tune_identification.toml", "tune_validation.toml"):
        pkg = resources.files("cfindi.tune").joinpath(f"data/{name}")
        assert pkg.read_text() == (ROOT / "missions" / name).read_text(), name
    opts = TuneOptions(uri="udp://127.0.0.1:19850")
    assert opts.identification.is_file() and opts.validation.is_file()
    load_mission(opts.identification)


def test_log_preset_and_list():
    m = mission_from_dict(base(mission={"name": "t", "mode": "onboard", "log": "identification"}))
    assert "gyro.x" in m.log and "ctrlINDI.cmd_thrust" in m.log
    m = mission_from_dict(base(mission={"name": "t", "mode": "onboard", "log": ["motor.m1", "motor.m1"]}))
    assert m.log == ("motor.m1",)
    with pytest.raises(ConfigError, match="log"):
        mission_from_dict(base(mission={"name": "t", "mode": "onboard", "log": "everything"}))


def test_builder_equals_the_demo_file_and_validates():
    from cfindi.mission.builder import MissionBuilder

    demo = load_mission(ROOT / "missions" / "demo.toml")
    b = (MissionBuilder("demo", mode="offboard", gains="firmware_like", telemetry_rate_hz=100)
         .arm().takeoff(0.5, 2.0, hold=2.0, criteria={"settle": {"tol": 0.05, "within": 3.5}})
         .hover(3.0, criteria={"max_error": {"limit": 0.05, "after": 0.0}})
         .steps([(0.5, 0.0, -0.5), (0.0, 0.0, -0.5), (1.0, 0.0, -0.5), (0.0, 0.0, -0.5)], 5.0,
                criteria={"settle": {"tol": 0.05, "within": 4.5}, "overshoot": 0.25})
         .disturb("attach_mass", 4.0, mass=0.005,
                  criteria={"max_deviation": 0.10, "settle": {"tol": 0.05, "within": 3.0}})
         .disturb("remove_mass", 2.0).land(2.0)).build()
    assert [(s.type, s.args, s.criteria) for s in b.steps] == \
        [(s.type, s.args, s.criteria) for s in demo.steps]
    with pytest.raises(ConfigError, match="airborne"):
        MissionBuilder("x").arm().hover(1.0).build()


def test_thrust_steps_bounded_and_need_the_thrust_log():
    from cfindi.mission.spec import mission_from_dict

    def mission(log, **ts):
        return {"mission": {"name": "t", "mode": "onboard", **({"log": log} if log else {})},
                "steps": [{"type": "arm"}, {"type": "takeoff", "height": 0.5},
                          {"type": "thrust_steps", **ts}, {"type": "land"}]}

    m = mission_from_dict(mission("identification"))
    assert m.steps[2].amplitude == 0.1 and m.steps[2].repeat == 2.0
    with pytest.raises(ConfigError, match="ctrlINDI.cmd_thrust"):
        mission_from_dict(mission(None))
    for bad in ({"amplitude": 0.3}, {"hold": 1.5}, {"repeat": 2.5}, {"settle": 0.1}):
        with pytest.raises(ConfigError, match="amplitude 0.02..0.2"):
            mission_from_dict(mission("identification", **bad))
