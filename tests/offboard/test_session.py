"""Interactive FlightSession against the mock through real cflib over UDP: offboard take-off,
hover (the mock's true state), go-to, land with motors off; the emergency stop wins (lockstep);
link loss hands over to the failsafe (real time)."""
from __future__ import annotations

import logging
import threading

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.link import Vehicle
from cfindi.link.commands import SUPERVISOR_BITS
from cfindi.logs import read_log
from cfindi.offboard.safety import SafetyConfig
from cfindi.offboard.session import FlightSession

logging.getLogger("cflib").setLevel(logging.CRITICAL)

#: in-process mock + ground station + another test worker on 2 cores (tests/mission/conftest.py)
SAFETY = SafetyConfig(stale_s=0.45)


@pytest.fixture
def vehicle(lockstep_pair, tmp_path, monkeypatch):
    """A lockstep mock and a Vehicle on its clock (the session takes the vehicle's clock)."""
    monkeypatch.setenv("CFINDI_CACHE", str(tmp_path / "cache"))
    m, clk = lockstep_pair(seed=3)
    v = Vehicle(m.uri, clock=clk)
    v.connect(10.0)
    yield m, v
    v.close()


@pytest.fixture
def rt_vehicle(mock_factory, tmp_path, monkeypatch):
    monkeypatch.setenv("CFINDI_CACHE", str(tmp_path / "cache"))
    m = mock_factory(speed="realtime", seed=3)
    v = Vehicle(m.uri)
    v.connect(10.0)
    yield m, v
    v.close()


def _truth(m) -> np.ndarray:
    """The mock's true position, world NED [m]."""
    return m.read(lambda veh: veh.x[0, 0:3].copy())


def _truth_errors(m, stream, target, n: int) -> np.ndarray:
    """|truth - target| [m] at each of the next ``n`` telemetry samples (paced by the stream)."""
    errs, seq = [], stream.sequence
    for _ in range(n):
        assert stream.wait_next(seq, 30.0) is not None, "telemetry stopped"
        seq = stream.sequence
        errs.append(float(np.linalg.norm(_truth(m) - target)))
    return np.array(errs)


def _supervisor_locked(v, samples: int = 40) -> bool:
    """Wait (up to ``samples`` samples of ``supervisor.info`` at 20 Hz) for the locked bit."""
    bit = next(b for b, name in SUPERVISOR_BITS.items() if name == "is_locked")
    stream = v.telemetry.subscribe(["supervisor.info"], 20.0)
    try:
        seq = 0
        for _ in range(samples):
            sample = stream.wait_next(seq, 30.0)
            assert sample is not None, "no supervisor.info telemetry"
            seq = stream.sequence
            if int(sample.values["supervisor.info"]) >> bit & 1:
                return True
        return False
    finally:
        stream.stop()


#: what the vehicle's commander holds while flying: RPYT from the host outer loop (offboard) or
#: position setpoints (generic commander type 7) for the firmware outer loop (onboard)
SETPOINT_SOURCE = {"offboard": "rpyt", "onboard": "generic7"}


@pytest.mark.parametrize("mode", ["offboard", "onboard"])
def test_takeoff_hover_goto_land(vehicle, mode, tmp_path):
    m, v = vehicle
    s = FlightSession(v, mode, gains="firmware_like", safety=SAFETY,
                      log_path=tmp_path / f"{mode}.csv")
    events = []
    s.events.connect(events.append)
    assert s.start().wait(30.0), [e.text for e in events]
    assert s.state == "ground"
    if mode == "offboard":
        assert s.setup.gains.name == "firmware_like" and s.setup.gains.outer_rate_hz == 100.0
        assert "k_xi=1/1/1" in s.gains_label
    else:
        assert s.setup is None and s.gains is None and "posCtrlIndi" in s.gains_label
    z0 = float(_truth(m)[2])
    take = s.takeoff(0.5, 1.0)
    assert not take.done.is_set()  # returns at once; the worker flies it
    assert take.wait(30.0), take.message
    target = np.array([0.0, 0.0, z0 - 0.5])
    hover = _truth_errors(m, s.loop.stream, target, 200)[100:]  # 1 s of hover after 1 s
    print(f"{mode} hover 1 s, true error: max {hover.max():.4f} m, rms "
          f"{np.sqrt(np.mean(hover ** 2)):.4f} m")
    assert hover.max() < 0.05, f"hover error (truth) {hover.max():.3f} m"
    assert m.read(lambda veh: veh.active_setpoint.source) == SETPOINT_SOURCE[mode]
    go = s.go_to((0.3, 0.0, z0 - 0.5), yaw=0.0, duration=1.0)
    assert go.wait(30.0), go.message
    after = _truth_errors(m, s.loop.stream, target + [0.3, 0, 0], 150)[100:]  # 0.5 s after 1 s
    print(f"{mode}: after the 0.3 m go-to, true error: max {after.max():.4f} m")
    assert after.max() < 0.05, f"go-to error (truth) {after.max():.3f} m"
    # a go-to back, stopped half-way by hold(): the go-to is superseded, the reference frozen
    back = s.go_to((0.0, 0.0, z0 - 0.5), duration=2.0)
    _truth_errors(m, s.loop.stream, target, 60)  # ~0.6 s of the ramp
    held = s.hold()
    assert held.wait(30.0) and back.done.is_set() and not back.ok and "superseded" in back.message
    x_held = float(s.loop.reference.target()[0])
    assert 0.05 < x_held < 0.28, x_held
    _truth_errors(m, s.loop.stream, target, 30)
    assert float(s.loop.reference.target()[0]) == x_held  # it stays there
    land = s.land(1.0)
    assert land.wait(30.0), land.message
    assert s.state == "landed" and not s.airborne
    ctrl = s.controller
    met = ctrl.metrics()
    print(f"{mode} host loop: {met.steps} steps, {met.rate_hz:.1f} Hz, latency p50 {met.latency_p50_ms:.2f} ms")
    assert met.steps > 300 and met.rate_hz > 70, met  # the host loop / setpoints really ran
    s.close()
    assert s.state == "closed" and not s._thread.is_alive()
    assert _truth(m)[2] > z0 - 0.05  # on the ground (NED z up to 5 cm above it)
    seq = v.telemetry.subscribe(["motor.m1", "motor.m2", "motor.m3", "motor.m4"], 20.0)
    sample = seq.wait_next(0, 30.0)
    assert sample is not None and all(val == 0 for val in sample.values.values())  # motors off
    seq.stop()
    kinds = [e.kind for e in events]
    failed = [e.text for e in events if e.kind in ("failed", "error")]
    assert "done" in kinds and failed == ["go_to: superseded by hold"], failed
    assert s.takeoff(0.5, 1.0).done.is_set()  # a closed session refuses at once
    # the flight log: complete, the climb to 0.5 m in it, every session event in its sidecar
    log = read_log(tmp_path / f"{mode}.csv")
    assert not log.truncated and log.meta.source == "cfindi session"
    assert log.meta.controller["mode"] == mode and log.meta.vehicle["uri"] == m.uri
    t, z = log.series("stateEstimate.z")
    z_ground = -z0  # ENU up [m] of the take-off point
    assert len(t) > 300 and abs(z.max() - z_ground - 0.5) < 0.06 and z[-1] < z_ground + 0.05, \
        (len(t), z_ground, z.max(), z[-1])
    _, ref_d = log.series("host.ref_d")
    assert abs(ref_d.min() - (z0 - 0.5)) < 1e-6  # the reference flown, NED [m]
    states = [e["state"] for e in log.meta.events if e["kind"] == "state"]
    assert {"takeoff", "moving", "flying", "landing", "landed", "closed"} <= set(states), states
    assert any("superseded by hold" in e["text"] for e in log.meta.events)


def test_estop_wins_and_bad_targets_are_refused(vehicle, tmp_path):
    m, v = vehicle
    (tmp_path / "file").write_text("")  # a flight log that cannot be written: nothing flies
    bad = FlightSession(v, "offboard", safety=SAFETY, log_path=tmp_path / "file" / "f.csv")
    start = bad.start()
    assert not start.wait(30.0) and "cannot write the flight log" in start.message
    assert not bad.takeoff(0.5, 1.0).wait(30.0) and bad.state == "error"
    bad.close()
    s = FlightSession(v, "offboard", safety=SAFETY)
    with pytest.raises(ConfigError, match="geofence"):
        s.go_to((5.0, 0.0, -0.5))  # refused before anything is queued
    with pytest.raises(ConfigError):
        s.go_to((float("nan"), 0.0, -0.5))
    assert s.start().wait(30.0)
    refused = s.go_to((0.2, 0.0, -0.5))
    assert not refused.wait(30.0) and "take off first" in refused.message
    climbing = threading.Event()
    s.events.connect(lambda e: climbing.set() if e.state == "takeoff" else None)
    z0 = float(_truth(m)[2])
    take = s.takeoff(0.5, 2.0)
    assert climbing.wait(30.0)
    stream, seq = s.loop.stream, s.loop.stream.sequence
    while float(_truth(m)[2]) > z0 - 0.15:  # e-stop during the climb
        assert stream.wait_next(seq, 30.0) is not None
        seq = stream.sequence
    s.emergency_stop()
    assert take.done.wait(30.0) and not take.ok  # the command in progress fails
    assert s.stopped.wait(30.0)  # the controller latched ESTOP at its next step
    assert s.state == "estop" and s.controller.safety.mode.value == "estop"
    later = s.go_to((0.0, 0.0, -0.5))
    assert not later.wait(30.0) and "emergency stop" in later.message
    assert _supervisor_locked(v)  # the supervisor latched the stop: motors off
    s.close()
    assert s.controller.safety.mode.value == "estop"  # still latched after close


@pytest.mark.realtime
def test_link_loss_hands_over_to_the_failsafe(rt_vehicle, tmp_path):
    m, v = rt_vehicle
    s = FlightSession(v, "offboard", safety=SAFETY, log_path=tmp_path / "loss.csv")
    z0 = float(_truth(m)[2])
    assert s.takeoff(0.4, 1.0).wait(15.0)
    moving = s.go_to((0.3, 0.0, z0 - 0.4), duration=3.0)
    m.go_silent(1.0)
    assert moving.done.wait(5.0) and not moving.ok
    assert s.state == "failsafe" and ("link lost" in moving.message or "stale" in moving.message)
    assert not s.go_to((0.0, 0.0, -0.4)).wait(3.0)  # refused while the failsafe lands
    s.close()  # waits for the failsafe's landing, then detaches
    assert s.controller.safety.mode.value == "stopped"
    # the failsafe is in the flight log with its reason
    fs = [e for e in read_log(tmp_path / "loss.csv").meta.events if e["kind"] == "failsafe"]
    assert fs and any("link lost" in e["text"] or "stale" in e["text"] for e in fs), fs
    assert float(_truth(m)[2]) > z0 - 0.1, "not on the ground after the failsafe landing"


def test_failsafe_on_the_ground_never_spins_the_motors(vehicle, tmp_path):
    """Regression: a failsafe before take-off went to HOVER, whose position setpoint at the
    ground point makes the firmware outer loop ramp the thrust up (firmware-indi.md 2.1); on the
    ground the failsafe now stops (motors stay off)."""
    m, v = vehicle
    s = FlightSession(v, "onboard", safety=SAFETY)
    assert s.start().wait(30.0)
    assert s.state == "ground"
    for conf in s.loop.stream._configs:  # telemetry stops: the stale-telemetry failsafe
        conf.stop()
    pwm = []
    deadline = s.clock() + 5.0
    while s.clock() < deadline and not s.stopped.is_set():  # the whole failsafe sequence
        pwm.append(m.read(lambda veh: max(veh.pwm)))
        s.stopped.wait(0.02)
    assert s.stopped.is_set(), s.controller.safety
    for _ in range(25):  # and 0.5 s after it
        pwm.append(m.read(lambda veh: max(veh.pwm)))
        s.stopped.wait(0.02)
    assert max(pwm) == 0, f"motors ran on the ground during the failsafe (pwm {max(pwm)})"
    assert s.controller.safety.mode.value == "stopped"
    assert "on the ground" in s.controller.safety.reason
    s.close()
