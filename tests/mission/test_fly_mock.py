"""Missions flown on the mock through real cflib over UDP: both modes meet the demo criteria
(two vehicles flying at once); failsafes fire on link loss, stale telemetry and geofence breach."""
from __future__ import annotations

import threading

import pytest

from cfindi.logs import read_log
from cfindi.mission import MissionRunner, mission_from_dict
from cfindi.offboard.safety import Mode

from .conftest import hover_only, short_demo


def _check_demo(rep, out, mode):
    assert rep.status == "completed", rep.reason
    failed = [f"{s.title}: {r.criterion}: {r.detail}" for s in rep.steps for r in s.results
              if not r.passed]
    assert not failed, (mode, failed)
    # the mock's ground truth agrees with the estimate-based criteria
    hover = next(s for s in rep.steps if s.type == "hover")
    assert hover.figures["hover.max_truth_error_m"] < 0.06
    log = read_log(out / f"short_{mode}.csv")
    assert len(log) > 1000 and "host.ref_n" in log and log.events("mass_attach")
    if mode == "offboard":
        # two mocks + two ground stations share this interpreter beside another test worker:
        # late/lost log samples lower the per-sample loop rate; the 100 Hz target itself is
        # measured by `cfindi bench offboard` (docs/link-missions.md)
        assert 80.0 < rep.loop["rate_hz"] < 110.0
        assert rep.loop["latency_p50_ms"] < 1.0  # host compute + send, on a loaded CI box


def test_short_demo_both_modes_two_vehicles_at_once(mocks, tmp_path):
    """Both modes fly the (shortened) demo and meet its criteria, on two mocks at the same time."""
    runners = {mode: MissionRunner(mission_from_dict(short_demo(mode)), uri=mocks(seed=s).uri,
                                   out_dir=tmp_path / mode)
               for mode, s in (("onboard", 1), ("offboard", 2))}
    for r in runners.values():
        r.start()
    for mode, r in runners.items():
        _check_demo(r.join(60.0), tmp_path / mode, mode)


def _fly_async(m, mission, tmp_path):
    runner = MissionRunner(mission_from_dict(mission), uri=m.uri, out_dir=tmp_path)
    hovering = threading.Event()
    runner.progress.connect(lambda p: hovering.set() if p.kind == "start" and "hover" in p.title
                            else None)
    runner.start()
    assert hovering.wait(15.0)
    return runner


def _check_failsafe(rep, reason: str):
    assert rep.status == "aborted" and reason in rep.reason, (rep.status, rep.reason)
    modes = [e[1] for e in rep.failsafe_events]
    assert modes[:1] == ["hover"] and modes[-1] == "stopped", modes
    return modes


def test_link_loss_failsafe_hover_land_stop(mocks, tmp_path):
    m = mocks()
    runner = _fly_async(m, hover_only("offboard", 8.0), tmp_path)
    runner._wake.wait(0.5)
    m.go_silent(1.0)  # both directions dead for 1 s: the firmware would level out at 0.5 s
    rep = runner.join(30.0)
    # the first symptom is stale telemetry (0.25 s), then the link monitor (0.35 s)
    _check_failsafe(rep, "link lost")
    assert rep.link["losses"] == 1
    # the background reconnect (so the landing is commanded before the firmware's 2 s cut-off)
    # is best effort: under heavy CI load the handshake can outlast the landing sequence
    log = read_log(rep.log)
    assert log.events("failsafe")
    z = m.read(lambda v: float(v.x[0, 2]))
    assert z > -0.1, f"vehicle not on the ground after the failsafe (NED z {z:.2f} m)"


def test_stale_telemetry_failsafe(mocks, tmp_path):
    m = mocks()
    runner = _fly_async(m, hover_only("offboard", 8.0), tmp_path)
    runner._wake.wait(0.5)
    for conf in runner.flight.ctrl.stream._configs:  # the log stops, the link (pings) stays up
        conf.stop()
    rep = runner.join(30.0)
    _check_failsafe(rep, "stale telemetry")


def test_geofence_breach_failsafe(mocks, tmp_path):
    m = mocks()
    mission = hover_only("offboard", 8.0, fence_min=[-0.4, -0.4, -1.0], fence_max=[0.4, 0.4, 0.5])
    runner = _fly_async(m, mission, tmp_path)
    # a faulty reference (not loadable from a mission file: targets outside the fence are refused)
    runner.flight.reference.step_to((1.5, 0.0, -0.5), runner.clock())
    rep = runner.join(30.0)
    _check_failsafe(rep, "geofence")
    x = m.read(lambda v: float(v.x[0, 0]))
    assert x < 0.6, f"the vehicle kept going after the breach (x = {x:.2f} m)"


def test_emergency_stop_wins(mocks, tmp_path):
    m = mocks()
    runner = _fly_async(m, hover_only("offboard", 8.0), tmp_path)
    runner.emergency_stop()
    rep = runner.join(20.0)
    assert rep.status in ("aborted", "cancelled")
    assert runner.flight.ctrl.safety.mode == Mode.ESTOP
    assert m.read(lambda v: max(v.pwm)) == 0
