"""Missions flown on the mock through real cflib over UDP: both modes meet the demo criteria
(two vehicles flying at once, lockstep); failsafes fire on link loss and stale telemetry (real
time: ``-m realtime``) and on a geofence breach (lockstep)."""
from __future__ import annotations

import threading
import time

import pytest

from cfindi.logs import read_log
from cfindi.mission import MissionRunner, mission_from_dict
from cfindi.offboard.safety import Mode

from tests.mock.conftest import wait_until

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
    if mode == "offboard":  # lockstep: one step per period of sim time, none missed
        assert abs(rep.loop["rate_hz"] - 100.0) < 1e-6 and rep.loop["missed"] == 0


def test_short_demo_both_modes_two_vehicles_at_once(lockstep_pair, tmp_path):
    """Both modes fly the (shortened) demo and meet its criteria, on two lockstep mocks at the
    same time (each with its own clock)."""
    runners = {}
    for mode, seed in (("onboard", 1), ("offboard", 2)):
        m, clk = lockstep_pair(seed=seed)
        runners[mode] = MissionRunner(mission_from_dict(short_demo(mode)), uri=m.uri,
                                      out_dir=tmp_path / mode, clock=clk)
    for r in runners.values():
        r.start()
    for mode, r in runners.items():
        _check_demo(r.join(120.0), tmp_path / mode, mode)


def _fly_async(m, mission, tmp_path, clock=None):
    """Start ``mission``; return once its hover step has started and the vehicle (ground truth)
    is within 5 cm of the 0.5 m hover height."""
    runner = MissionRunner(mission_from_dict(mission), uri=m.uri, out_dir=tmp_path, clock=clock)
    hovering = threading.Event()
    runner.progress.connect(lambda p: hovering.set() if p.kind == "start" and "hover" in p.title
                            else None)
    runner.start()
    assert hovering.wait(30.0)
    assert wait_until(lambda: abs(m.read(lambda v: float(v.x[0, 2])) + 0.5) < 0.05)  # 30 s
    return runner


def _check_failsafe(rep, reason: str):
    assert rep.status == "aborted" and reason in rep.reason, (rep.status, rep.reason)
    modes = [e[1] for e in rep.failsafe_events]
    assert modes[:1] == ["hover"] and modes[-1] == "stopped", modes
    return modes


def _truth_until_done(m, runner, timeout: float = 30.0) -> list[tuple[float, float, float]]:
    """(sim time [s], NED z [m], NED vz [m/s]) of the vehicle, sampled every ~20 ms of wall time
    until the mission thread has ended."""
    out: list[tuple[float, float, float]] = []
    deadline = time.monotonic() + timeout
    while runner._thread.is_alive() and time.monotonic() < deadline:
        out.append(m.server.call(lambda: (m.server.clock.t, float(m.vehicle.x[0, 2]),
                                          float(m.vehicle.x[0, 5]))))
        threading.Event().wait(0.02)
    out.append(m.server.call(lambda: (m.server.clock.t, float(m.vehicle.x[0, 2]),
                                      float(m.vehicle.x[0, 5]))))
    return out


#: a failsafe landing descends at land_speed (0.3 m/s) and cuts the motors below stop_height
#: (0.05 m): that last drop reaches sqrt(2 g 0.05) = 1.0 m/s; a fall from the 0.5 m hover
#: reaches 3.1 m/s. 2.0 m/s (a drop from 0.2 m) separates the two.
MAX_LANDING_DESCENT_MS = 2.0


@pytest.mark.realtime
def test_link_loss_failsafe_hover_land_stop(mocks, tmp_path):
    m = mocks()
    runner = _fly_async(m, hover_only("offboard", 8.0), tmp_path)
    m.go_silent(1.0)  # both directions dead for 1 s: the firmware would level out at 0.5 s
    truth = _truth_until_done(m, runner)
    rep = runner.join(30.0)
    # the first symptom is stale telemetry (0.25 s), then the link monitor (0.35 s)
    _check_failsafe(rep, "link lost")
    assert rep.link["losses"] == 1
    # the background reconnect (so the landing is commanded before the firmware's 2 s cut-off)
    # is best effort: under heavy CI load the handshake can outlast the landing sequence
    log = read_log(rep.log)
    assert log.events("failsafe")
    z = [p[1] for p in truth]
    vz = [p[2] for p in truth]
    assert z[-1] > -0.05, f"vehicle not on the ground after the failsafe (NED z {z[-1]:.2f} m)"
    # it came down under control, not as a fall (NED: +vz = down)
    assert max(vz) < MAX_LANDING_DESCENT_MS, f"descent at {max(vz):.2f} m/s: a fall"
    assert m.read(lambda v: max(v.pwm)) == 0


def test_stale_telemetry_failsafe(lockstep_pair, tmp_path):
    """Lockstep: the stale-telemetry timer runs on sim time (the clock ticks on, the log stops)."""
    m, clk = lockstep_pair()
    runner = _fly_async(m, hover_only("offboard", 8.0), tmp_path, clk)
    for conf in runner.flight.ctrl.stream._configs:  # the log stops, the link (pings) stays up
        conf.stop()
    rep = runner.join(60.0)
    _check_failsafe(rep, "stale telemetry")
    # it came down and stopped: on the ground, motors off (simulate 20 ms more by hand: the
    # mission is over, nobody acknowledges periods)
    m.advance(0.02)
    z = m.read(lambda v: float(v.x[0, 2]))
    assert z > -0.1, f"vehicle not on the ground after the failsafe (NED z {z:.2f} m)"
    assert m.read(lambda v: max(v.pwm)) == 0


def test_geofence_breach_failsafe(lockstep_pair, tmp_path):
    m, clk = lockstep_pair()
    mission = hover_only("offboard", 8.0, fence_min=[-0.4, -0.4, -1.0], fence_max=[0.4, 0.4, 0.5])
    runner = _fly_async(m, mission, tmp_path, clk)
    # a faulty reference (not loadable from a mission file: targets outside the fence are refused)
    runner.flight.reference.step_to((1.5, 0.0, -0.5), runner.clock())
    rep = runner.join(60.0)
    _check_failsafe(rep, "geofence")
    x = m.read(lambda v: float(v.x[0, 0]))
    assert x < 0.6, f"the vehicle kept going after the breach (x = {x:.2f} m)"


def test_emergency_stop_wins(lockstep_pair, tmp_path):
    m, clk = lockstep_pair()
    runner = _fly_async(m, hover_only("offboard", 8.0), tmp_path, clk)
    runner.emergency_stop()
    rep = runner.join(60.0)
    assert rep.status in ("aborted", "cancelled")
    assert runner.flight.ctrl.safety.mode == Mode.ESTOP
    # the mission is over, so nobody acknowledges periods: simulate the next 20 ms by hand
    m.advance(0.02)
    assert m.read(lambda v: max(v.pwm)) == 0
