"""Every setpoint type moves the vehicle the right way (signs!) through cflib + real UDP.

Stepped clock: the test sends a setpoint with cflib (a UDP datagram), then advances the
simulation; the mock serves packets between steps. Ground truth is read with ``m.read``
(firmware world ENU from sim.*: x forward, y left, z up).
"""
from __future__ import annotations

import pytest

from tests.mock.conftest import set_and_wait, wait_until


def _truth(m) -> dict:
    def f(v):
        c = v.io._fw()
        return {k[4:]: c[k] for k in c if k.startswith("sim.")} | {
            "state": v.supervisor.state.name, "flying": v.supervisor.is_flying}
    return m.read(f)


def _stream(m, send, seconds: float, every: float = 0.05) -> dict:
    for _ in range(int(round(seconds / every))):
        send()
        m.advance(every)
    return _truth(m)


@pytest.fixture
def flying(mock_factory, cflib_connect):
    """A mock (INDI) hovering at 0.5 m after a position-setpoint take-off, and its cflib."""
    m = mock_factory(speed="stepped", seed=11, controller=3)
    cf = cflib_connect(m)
    t = _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0), 3.0)
    assert t["z"] == pytest.approx(0.5, abs=0.05) and t["flying"]
    return m, cf


def test_position_setpoint(flying):
    m, cf = flying
    t = _stream(m, lambda: cf.commander.send_position_setpoint(0.6, -0.4, 0.8, 0), 4.0)
    assert t["x"] == pytest.approx(0.6, abs=0.05)
    assert t["y"] == pytest.approx(-0.4, abs=0.05)
    assert t["z"] == pytest.approx(0.8, abs=0.05)


def test_velocity_world_setpoint(flying):
    m, cf = flying
    t0 = _truth(m)
    t = _stream(m, lambda: cf.commander.send_velocity_world_setpoint(0.3, -0.2, 0.1, 0), 2.0)
    assert t["vx"] == pytest.approx(0.3, abs=0.08) and t["vy"] == pytest.approx(-0.2, abs=0.08)
    assert t["vz"] == pytest.approx(0.1, abs=0.08)
    assert t["x"] > t0["x"] + 0.3 and t["y"] < t0["y"] - 0.2 and t["z"] > t0["z"] + 0.1


def test_hover_setpoint(flying):
    m, cf = flying
    t0 = _truth(m)
    t = _stream(m, lambda: cf.commander.send_hover_setpoint(0.3, 0.0, 0.0, 0.7), 2.5)
    assert t["vx"] > 0.15 and t["x"] > t0["x"] + 0.3  # yaw ~ 0: body x = world x
    assert t["z"] == pytest.approx(0.7, abs=0.06)


def test_zdistance_setpoint_attitude_signs(flying):
    m, cf = flying
    t = _stream(m, lambda: cf.commander.send_zdistance_setpoint(5.0, 0.0, 0.0, 0.5), 1.0)
    assert t["roll"] == pytest.approx(5.0, abs=1.0)  # + roll = right wing down
    assert t["vy"] < -0.2  # -> moves right = -y in the firmware world
    assert t["z"] == pytest.approx(0.5, abs=0.08)
    # the logged estimate agrees with the truth in the firmware's frames and signs
    est = m.read(lambda v: {k: v.io._fw()[k] for k in (
        "stateEstimate.roll", "stateEstimate.vy", "stateEstimate.z", "gyro.x", "acc.y")})
    assert est["stateEstimate.roll"] == pytest.approx(t["roll"], abs=0.5)
    assert est["stateEstimate.vy"] == pytest.approx(t["vy"], abs=0.08)
    assert est["stateEstimate.z"] == pytest.approx(t["z"], abs=0.03)


def test_full_state_setpoint(flying):
    m, cf = flying
    send = lambda: cf.commander.send_full_state_setpoint(  # noqa: E731
        (0.4, 0.3, 0.6), (0, 0, 0), (0, 0, 0), (0, 0, 0, 1), 0, 0, 0)
    t = _stream(m, send, 4.0)
    assert t["x"] == pytest.approx(0.4, abs=0.05) and t["y"] == pytest.approx(0.3, abs=0.05)
    assert t["z"] == pytest.approx(0.6, abs=0.05)


def test_legacy_rpyt_thrust_lock_and_pitch_sign(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=12, controller=3)
    cf = cflib_connect(m)
    t = _stream(m, lambda: cf.commander.send_setpoint(0, 0, 0, 45000), 0.5)
    assert not t["flying"] and t["z"] < 0.01  # locked until a zero-thrust packet
    assert m.read(lambda v: v.pwm) == [0, 0, 0, 0]
    cf.commander.send_setpoint(0, 0, 0, 0)  # unlock
    t = _stream(m, lambda: cf.commander.send_setpoint(0, 0, 0, 50000), 0.8)
    assert t["z"] > 0.1 and t["vz"] > 0.2  # climbs
    # cflib user pitch + = nose down (it sends -pitch): accelerate forward (+x)
    t = _stream(m, lambda: cf.commander.send_setpoint(0, 8.0, 0, 42000), 0.6)
    assert t["pitch"] < -4.0 and t["vx"] > 0.1  # stateEstimate legacy pitch: + = nose up


def test_manual_setpoint(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=13, controller=3)
    cf = cflib_connect(m)
    t = _stream(m, lambda: cf.commander.send_setpoint_manual(0, 0, 0, 80, False), 0.6)
    assert t["z"] > 0.1 and t["vz"] > 0.2


def test_stop_setpoint_cuts_motors(flying):
    m, cf = flying
    cf.commander.send_stop_setpoint()
    m.advance(0.05)
    assert m.read(lambda v: v.pwm) == [0, 0, 0, 0]
    m.advance(1.0)
    assert _truth(m)["z"] < 0.02  # fell to the floor


def test_notify_stop_hands_over_to_high_level(flying):
    m, cf = flying
    cf.commander.send_notify_setpoint_stop()
    cf.high_level_commander.go_to(0.0, 0.0, 1.0, 0.0, 1.5)
    m.advance(4.5)
    assert _truth(m)["z"] == pytest.approx(1.0, abs=0.05)


def test_crtp_setpoint_overrides_high_level(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=14, controller=3)
    cf = cflib_connect(m)
    cf.high_level_commander.takeoff(0.5, 1.5)
    m.advance(2.5)
    assert wait_until(lambda: m.read(lambda v: v.hl.active))
    t = _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.3, 0), 2.0)
    assert not m.read(lambda v: v.hl.active)  # the planner was stopped by priority CRTP
    assert t["z"] == pytest.approx(0.3, abs=0.05)


def test_pid_controller_flies_too(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=15)  # boot default: auto -> PID, as the firmware
    cf = cflib_connect(m)
    assert cf.param.get_value("stabilizer.controller") == "1"
    t = _stream(m, lambda: cf.commander.send_position_setpoint(0.3, 0.2, 0.5, 0), 4.0)
    assert t["z"] == pytest.approx(0.5, abs=0.05)
    assert t["x"] == pytest.approx(0.3, abs=0.07) and t["y"] == pytest.approx(0.2, abs=0.07)


def test_rpyt_althold_flight_mode(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=16, controller=3)
    cf = cflib_connect(m)
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0), 2.5)
    set_and_wait(cf, m, "flightmode.althold", 1)
    # thrust above mid-stick = climb: vz = (thrust - 32767)/32767 m/s
    t = _stream(m, lambda: cf.commander.send_setpoint(0, 0, 0, 32767 + 9830), 1.5)
    assert t["vz"] == pytest.approx(0.3, abs=0.08)
    t = _stream(m, lambda: cf.commander.send_setpoint(0, 0, 0, 32767), 1.5)
    assert abs(t["vz"]) < 0.06  # mid-stick holds the altitude


def test_cppm_emulation_packet(mock_factory):
    """Generic type 3 is not sent by cflib: raw packet through real UDP (RC-transmitter style)."""
    import socket
    import struct

    m = mock_factory(speed="stepped", seed=17, controller=3)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", m.port))
    try:
        # roll stick right of centre (1600 -> -0.2 * 50 deg = -10 deg: fw inverts), thrust 75 %,
        # aux0 high = self-levelling
        pkt = b"\x7c" + struct.pack("<BB5H", 3, 1, 1600, 1500, 1500, 1750, 2000)
        for _ in range(40):
            s.send(pkt)
            m.advance(0.02)
        sp = m.read(lambda v: v.commander.setpoint)
        assert sp.source == "generic3" and sp.attitude[0] == pytest.approx(-10.0)
        assert sp.thrust == pytest.approx(0.75 * 65535)
        assert _truth(m)["z"] > 0.05  # 75 % thrust climbs
    finally:
        s.close()
