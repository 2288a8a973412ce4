"""Arming through the supervisor, HL commander take-off / go_to / land with the hand-over from
streamed setpoints (notify_setpoint_stop), against the mock over UDP."""
from __future__ import annotations

import threading

import numpy as np

from cfindi import frames
from cfindi.fw import link_names as N
from cfindi.link import PositionSetpoint, Vehicle
from mock import MockCrazyflie


def _wait_alt(stream, pred, timeout):
    """Wait (on telemetry samples) until pred(altitude [m]) holds; returns the last altitude."""
    ev = threading.Event()
    last = [np.nan]

    def on(s):
        last[0] = s["stateEstimate.z"]
        if pred(last[0]):
            ev.set()

    stream.on_sample.connect(on)
    ok = ev.wait(timeout)
    stream.on_sample.disconnect(on)
    return ok, last[0]


def test_arm_takeoff_handover_goto_land(tmp_path):
    m = MockCrazyflie(port=0, seed=5, require_arming=True)
    v = Vehicle(m.uri, cache_dir=tmp_path)
    try:
        v.connect(10.0)
        assert not v.supervisor_state()["is_armed"]
        v.arm()
        assert v.supervisor_state()["is_armed"]
        v.params.set(N.CONTROLLER, N.CONTROLLER_INDI)
        tel = v.telemetry.subscribe(list(N.POS), 50)
        v.takeoff(0.5, 1.5)
        ok, z = _wait_alt(tel, lambda z: z > 0.45, 6.0)
        assert ok, f"HL take-off reached {z:.2f} m"
        # low-level position setpoints take over (CRTP priority stops the HL planner) ...
        v.streamer.send(PositionSetpoint((0.0, 0.0, -0.8)))
        ok, z = _wait_alt(tel, lambda z: z > 0.75, 6.0)
        assert ok, f"streamed setpoint reached {z:.2f} m"
        # ... and go_to hands back to the HL commander (notify_setpoint_stop first)
        v.go_to((0.3, 0.0, -0.6), 0.0, 1.5)
        assert not v.streamer.streaming
        ok, z = _wait_alt(tel, lambda z: abs(z - 0.6) < 0.05, 6.0)
        assert ok, f"HL go_to reached {z:.2f} m"
        x = m.read(lambda veh: float(veh.x[0, 0]))
        assert abs(x - 0.3) < 0.1
        v.land(1.5)
        ok, z = _wait_alt(tel, lambda z: z < 0.05, 8.0)
        assert ok, f"HL landing ended at {z:.2f} m"
    finally:
        v.close()
        m.stop()


def test_emergency_stop_cuts_the_motors_and_latches(tmp_path):
    m = MockCrazyflie(port=0, seed=6)
    v = Vehicle(m.uri, cache_dir=tmp_path)
    try:
        v.connect(10.0)
        tel = v.telemetry.subscribe(list(N.POS), 50)
        v.takeoff(0.4, 1.5)
        ok, _ = _wait_alt(tel, lambda z: z > 0.3, 6.0)
        assert ok
        v.emergency_stop()
        ok, z = _wait_alt(tel, lambda z: z < 0.02, 4.0)
        assert ok, z
        assert m.read(lambda veh: max(veh.pwm)) == 0
        v.streamer.send(PositionSetpoint((0.0, 0.0, -0.5)))  # refused: latched
        assert v.streamer.held is not None and v.streamer.estopped
        assert v.supervisor_state()["is_locked"] or m.read(lambda veh: max(veh.pwm)) == 0
    finally:
        v.close()
        m.stop()


def test_frames_position_setpoint_is_enu_for_the_firmware():
    assert frames.ned_position_setpoint_to_cflib((0.0, 0.0, -0.8), 0.0)[2] == 0.8
