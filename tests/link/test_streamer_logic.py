"""Streamer logic with a recording stand-in for cflib's commander (the link itself is tested
against the mock; this pins the order of packets the streamer chooses to send)."""
from __future__ import annotations

import threading
import types

from cfindi.link.setpoints import AttitudeSetpoint, PositionSetpoint
from cfindi.link.streamer import SetpointStreamer


class _Cmd:
    def __init__(self):
        self.calls = []
        self.ev = threading.Event()

    def _rec(self, *a):
        self.calls.append(a)
        self.ev.set()

    def send_setpoint(self, r, p, y, t):
        self._rec("rpyt", t)

    def send_position_setpoint(self, x, y, z, yaw):
        self._rec("pos", z)

    def send_stop_setpoint(self):
        self._rec("stop")

    def send_notify_setpoint_stop(self, ms=0):
        self._rec("notify")


def _vehicle():
    cmd = _Cmd()
    cf = types.SimpleNamespace(link=object(), commander=cmd,
                               supervisor=types.SimpleNamespace(send_emergency_stop=lambda: cmd._rec("estop")))
    return types.SimpleNamespace(cf=cf), cmd


def test_first_rpyt_from_idle_is_preceded_by_zero_thrust_unlock():
    v, cmd = _vehicle()
    s = SetpointStreamer(v, 100.0)
    try:
        assert s.push(AttitudeSetpoint(0.0, 0.0, 0.0, 30000))
        s.push(AttitudeSetpoint(0.0, 0.0, 0.0, 31000))
        assert [c for c in cmd.calls[:3]] == [("rpyt", 0), ("rpyt", 30000), ("rpyt", 31000)]
    finally:
        s.close()


def test_rpyt_after_position_streaming_is_not_unlocked_mid_air():
    v, cmd = _vehicle()
    s = SetpointStreamer(v, 100.0)
    try:
        s.push(PositionSetpoint((0.0, 0.0, -0.5)))
        s.push(AttitudeSetpoint(0.0, 0.0, 0.0, 30000))
        assert cmd.calls[:2] == [("pos", 0.5), ("rpyt", 30000)]
    finally:
        s.close()


def test_held_setpoint_is_resent_at_the_rate_and_release_notifies():
    v, cmd = _vehicle()
    s = SetpointStreamer(v, 100.0)
    try:
        s.send(PositionSetpoint((0.0, 0.0, -0.5)))
        done = threading.Event()
        while len([c for c in cmd.calls if c[0] == "pos"]) < 20:
            cmd.ev.clear()
            assert cmd.ev.wait(1.0)
        s.release()
        assert cmd.calls[-1] == ("notify",) and not s.streaming
        assert s.stats().rate_hz > 50
        done.set()
    finally:
        s.close()


def test_emergency_stop_latches_and_refuses_new_setpoints():
    v, cmd = _vehicle()
    s = SetpointStreamer(v, 100.0)
    try:
        s.emergency_stop()
        assert ("estop",) in cmd.calls and ("stop",) in cmd.calls
        assert not s.push(AttitudeSetpoint(0.0, 0.0, 0.0, 30000))
        s.send(PositionSetpoint((0.0, 0.0, -0.5)))
        assert not any(c[0] in ("rpyt", "pos") for c in cmd.calls)
    finally:
        s.close()
