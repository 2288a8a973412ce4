"""Arming through the supervisor, HL commander take-off / go_to / land with the hand-over from
streamed setpoints (notify_setpoint_stop), against a lockstep mock over UDP (its sim time
advances while the vehicle's LockstepClock is attached: the flights take a fraction of their
flight time, and the verdicts do not depend on the machine's load)."""
from __future__ import annotations

import threading

import numpy as np

from cfindi import frames
from cfindi.clock import LockstepClock
from cfindi.fw import link_names as N
from cfindi.link import PositionSetpoint, Vehicle
from cfindi.mock import MockCrazyflie
from tests.mock.conftest import DEADLINE_S, wait_until


def _state(v: Vehicle) -> dict[str, bool]:
    """The supervisor bits; one answer may take longer than the library's 0.2 s on a loaded
    machine (then it raises), so a test waits for it with a generous deadline."""
    return v.supervisor_state(timeout=DEADLINE_S)


def _wait_alt(v: Vehicle, stream, pred, timeout):
    """Wait (on telemetry samples) until pred(altitude [m]) holds within ``timeout`` [s] of
    *flight time* (the vehicle's lockstep clock: the verdict does not depend on how fast the
    machine runs the flight; was a wall-clock wait); returns the last altitude."""
    ev = threading.Event()
    last = [np.nan]

    def on(s):
        last[0] = s["stateEstimate.z"]
        if pred(last[0]):
            ev.set()

    stream.on_sample.connect(on)
    ok = v.clock.wait_for(ev.is_set, timeout, wake=ev)
    stream.on_sample.disconnect(on)
    return ok, last[0]


def test_arm_takeoff_handover_goto_land(tmp_path):
    m = MockCrazyflie(port=0, seed=5, require_arming=True, speed="lockstep")
    v = Vehicle(m.uri, cache_dir=tmp_path, clock=LockstepClock())
    try:
        v.connect(10.0)
        assert not _state(v)["is_armed"]
        # a lockstep mock's time starts with the link: its supervisor passes the pre-flight
        # checks (25 Hz) a few periods later; arming before that is refused, as the firmware does
        assert wait_until(lambda: _state(v)["can_be_armed"])
        v.arm(timeout=DEADLINE_S)
        assert _state(v)["is_armed"]
        v.params.set(N.CONTROLLER, N.CONTROLLER_INDI)
        tel = v.telemetry.subscribe(list(N.POS), 50)
        v.takeoff(0.5, 1.5)
        ok, z = _wait_alt(v, tel, lambda z: z > 0.45, 6.0)
        assert ok, f"HL take-off reached {z:.2f} m"
        # low-level position setpoints take over (CRTP priority stops the HL planner) ...
        v.streamer.send(PositionSetpoint((0.0, 0.0, -0.8)))
        ok, z = _wait_alt(v, tel, lambda z: z > 0.75, 6.0)
        assert ok, f"streamed setpoint reached {z:.2f} m"
        # ... and go_to hands back to the HL commander (notify_setpoint_stop first)
        v.go_to((0.3, 0.0, -0.6), 0.0, 1.5)
        assert not v.streamer.streaming
        ok, z = _wait_alt(v, tel, lambda z: abs(z - 0.6) < 0.05, 6.0)
        assert ok, f"HL go_to reached {z:.2f} m"
        x = m.read(lambda veh: float(veh.x[0, 0]))
        assert abs(x - 0.3) < 0.1
        v.land(1.5)
        ok, z = _wait_alt(v, tel, lambda z: z < 0.05, 8.0)
        assert ok, f"HL landing ended at {z:.2f} m"
    finally:
        v.close()
        m.stop()


def test_emergency_stop_cuts_the_motors_and_latches(tmp_path):
    m = MockCrazyflie(port=0, seed=6, speed="lockstep")
    v = Vehicle(m.uri, cache_dir=tmp_path, clock=LockstepClock())
    try:
        v.connect(10.0)
        tel = v.telemetry.subscribe(list(N.POS), 50)
        v.takeoff(0.4, 1.5)
        ok, _ = _wait_alt(v, tel, lambda z: z > 0.3, 6.0)
        assert ok
        v.emergency_stop()
        ok, z = _wait_alt(v, tel, lambda z: z < 0.02, 4.0)
        assert ok, z
        assert m.read(lambda veh: max(veh.pwm)) == 0
        held = v.streamer.held
        fresh = PositionSetpoint((0.0, 0.0, -0.5))
        v.streamer.send(fresh)  # refused by the ground station: latched
        assert v.streamer.estopped and v.streamer.held is held and held is not fresh
        # the vehicle latched too: a take-off setpoint sent past the streamer (straight through
        # cflib) every 10 ms for 0.5 s of flight time never starts the motors
        t_end = v.clock() + 0.5
        while v.clock() < t_end:
            v.cf.commander.send_position_setpoint(0.0, 0.0, 0.5, 0.0)
            t = v.clock()
            v.clock.wait_for(lambda: v.clock() >= t + 0.01, 1.0)
            assert m.read(lambda veh: max(veh.pwm)) == 0
        assert _state(v)["is_locked"]
        assert m.read(lambda veh: float(veh.x[0, 2])) > -0.02  # still on the ground (NED z)
    finally:
        v.close()
        m.stop()


def test_frames_position_setpoint_is_enu_for_the_firmware():
    assert frames.ned_position_setpoint_to_cflib((0.0, 0.0, -0.8), 0.0)[2] == 0.8
