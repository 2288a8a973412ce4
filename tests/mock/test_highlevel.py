"""High-level commander, supervisor, watchdog, emergency stop, swarm (cflib, real UDP)."""
from __future__ import annotations

import pytest
from cflib.crazyflie.swarm import CachedCfFactory, Swarm

from cfindi.mock import start_many
from tests.mock.conftest import close, set_and_wait, wait_until
from tests.mock.test_setpoints import _stream, _truth


def test_takeoff_goto_land(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=21, controller=3)
    cf = cflib_connect(m)
    hl = cf.high_level_commander
    hl.takeoff(0.6, 2.0)
    m.advance(4.0)
    t = _truth(m)
    assert t["z"] == pytest.approx(0.6, abs=0.03) and t["flying"]
    assert abs(t["x"]) < 0.03 and abs(t["y"]) < 0.03
    hl.go_to(0.8, -0.5, 0.9, 0.0, 3.0)
    m.advance(6.0)
    t = _truth(m)
    assert t["x"] == pytest.approx(0.8, abs=0.03) and t["y"] == pytest.approx(-0.5, abs=0.03)
    assert t["z"] == pytest.approx(0.9, abs=0.03)
    hl.go_to(-0.2, 0.2, 0.0, 0.0, 2.0, relative=True)  # relative move
    m.advance(5.0)
    t = _truth(m)
    assert t["x"] == pytest.approx(0.6, abs=0.03) and t["y"] == pytest.approx(-0.3, abs=0.03)
    hl.land(0.0, 3.0)
    m.advance(5.0)
    t = _truth(m)
    assert t["z"] < 0.02 and t["x"] == pytest.approx(0.6, abs=0.05)
    assert m.read(lambda v: v.pwm) == [0, 0, 0, 0]  # landing finished: motors stopped
    assert not m.read(lambda v: v.hl.active)
    m.advance(3.0)  # the stopped planner keeps publishing null setpoints: no watchdog lock
    assert m.read(lambda v: v.supervisor.state.name) in ("LANDED", "PRE_FLIGHT_NOT_PASSED",
                                                          "PRE_FLIGHT_PASSED", "READY_TO_FLY")
    hl.takeoff(0.4, 1.5)  # and it can take off again from where it landed
    m.advance(3.0)
    t = _truth(m)
    assert t["z"] == pytest.approx(0.4, abs=0.03) and t["x"] == pytest.approx(0.6, abs=0.05)


def test_hl_stop_cuts_motors(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=22, controller=3)
    cf = cflib_connect(m)
    cf.high_level_commander.takeoff(0.5, 1.0)
    m.advance(2.0)
    cf.high_level_commander.stop()
    m.advance(0.05)
    assert m.read(lambda v: v.pwm) == [0, 0, 0, 0]


def test_watchdog_level_out_then_lock(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=23, controller=3)
    cf = cflib_connect(m)
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0), 3.0)
    _stream(m, lambda: cf.commander.send_zdistance_setpoint(6.0, 0, 0, 0.5), 0.6)
    t = _truth(m)
    assert t["roll"] > 3.0  # commanded roll
    last_sp = m.read(lambda v: v.now_ms() - v.commander.age_ms(v.now_ms()))  # [ms]
    m.advance(1.2)  # > 500 ms without a setpoint: level out, altitude kept
    t = _truth(m)
    assert t["state"] == "WARNING_LEVEL_OUT"
    assert abs(t["roll"]) < 1.0 and t["z"] == pytest.approx(0.5, abs=0.1)
    # entered at the first 25 Hz supervisor tick after 500 ms (the transition time is kept)
    assert 500.0 < m.read(lambda v: v.supervisor.since_ms) - last_sp <= 540.0
    m.advance(1.0)  # > 2 s: motors off, locked
    t = _truth(m)
    assert t["state"] == "LOCKED" and m.read(lambda v: v.pwm) == [0, 0, 0, 0]
    assert 2000.0 < m.read(lambda v: v.supervisor.since_ms) - last_sp <= 2040.0
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0), 1.0)
    assert _truth(m)["z"] < 0.02  # stays locked until reboot
    cf.param.set_value("sim.reboot", 1)  # queued by cflib: sent when its param thread runs
    # the stepped clock only moves on advance(): step it until the write has arrived
    assert wait_until(lambda: (m.advance(0.02), _truth(m)["state"] != "LOCKED")[1], timeout=5.0)


def test_supervisor_bitfield_arming_and_emergency_stop(mock_factory, cflib_connect):
    # CONFIG_MOTORS_REQUIRE_ARMING=y: nothing flies before the arming request
    m = mock_factory(speed="stepped", seed=24, controller=3, require_arming=True)
    cf = cflib_connect(m)
    m.advance(0.2)
    sup = cf.supervisor
    # cflib's supervisor reads wait 0.2 s (wall) for the reply and then return 0: under load
    # that is a timeout, not the vehicle's state. Nothing is stepped meanwhile, so poll it.
    assert wait_until(lambda: sup.can_be_armed)
    assert not sup.is_armed and not sup.can_fly
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0), 0.5)
    assert _truth(m)["z"] < 0.01  # not armed: no thrust
    cf.supervisor.send_arming_request(True)
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0), 2.5)
    assert _truth(m)["z"] > 0.3
    bits = m.read(lambda v: v.supervisor_bitfield())
    assert bits & (1 << 1) and bits & (1 << 3) and bits & (1 << 4)  # armed, can fly, flying
    cf.supervisor.send_emergency_stop()
    m.advance(0.1)
    assert m.read(lambda v: v.pwm) == [0, 0, 0, 0]
    assert wait_until(lambda: cf.supervisor.is_locked)


def test_auto_arming_disarm_in_flight_locks(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=27, controller=3)  # CF2.1 default: auto-arming
    cf = cflib_connect(m)
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0), 2.0)
    assert m.read(lambda v: v.supervisor.is_armed)
    cf.supervisor.send_arming_request(False)
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0), 0.2)
    assert m.read(lambda v: v.supervisor.state.name) == "LOCKED"
    assert m.read(lambda v: v.pwm) == [0, 0, 0, 0]


def test_stabilizer_stop_param_is_emergency_stop(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=25, controller=3)
    cf = cflib_connect(m)
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.4, 0), 2.0)
    set_and_wait(cf, m, "stabilizer.stop", 1)
    m.advance(0.1)
    assert m.read(lambda v: v.pwm) == [0, 0, 0, 0]


def test_mass_disturbance_is_rejected(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=26, controller=3)
    cf = cflib_connect(m)
    send = lambda: cf.commander.send_position_setpoint(0, 0, 0.5, 0)  # noqa: E731
    _stream(m, send, 3.0)
    set_and_wait(cf, m, "sim.addMass", 0.005)
    assert m.read(lambda v: v.io.added_mass) == pytest.approx(0.005)
    t = _stream(m, send, 0.4)
    assert t["z"] < 0.49  # sagged under the extra 5 g
    t = _stream(m, send, 5.0)
    assert t["z"] == pytest.approx(0.5, abs=0.03)  # INDI recovers the altitude
    assert m.read(lambda v: v.vp.mass + v.io.added_mass) == pytest.approx(0.034)


def test_swarm_of_three():
    mocks = start_many(3, base_port=0, seed=30, controller=3, speed=3.0)  # 3x real time
    try:
        swarm = Swarm([m.uri for m in mocks], factory=CachedCfFactory(rw_cache=None))
        swarm.open_links()
        try:
            swarm.parallel_safe(lambda scf: scf.cf.high_level_commander.takeoff(0.4, 1.5))
            assert all(wait_until(lambda m=m: m.read(lambda v: -v.x[0, 2]) > 0.35)
                       for m in mocks)
            xs = [m.read(lambda v: v.x[0, 0]) for m in mocks]
            assert xs == pytest.approx([0.0, 0.5, 1.0], abs=0.05)  # own start positions
        finally:
            for m, scf in zip(mocks, swarm._cfs.values()):
                close(scf.cf, m)
        assert all(not m.errors for m in mocks)
    finally:
        for m in mocks:
            m.stop()


def test_tumble_logic_crash_and_recovery(mock_factory, cflib_connect):
    """The plant keeps a vehicle on the floor level (and in flight the accelerometer always
    reads thrust along body z), so a physical tumble cannot happen in the sim: the tumble
    condition is driven with synthetic accelerometer values, the recovery goes through cflib."""
    from cfindi.mock.supervisor import State, Supervisor

    sup = Supervisor()
    for _ in range(10):
        sup.update(40.0, (0.0, 0.0, 1.0), False, 0.0, True, 0.0)
    assert sup.state == State.READY_TO_FLY and sup.can_fly
    for _ in range(20):  # 0.8 s tilted beyond 60 deg: not yet
        sup.update(40.0, (0.8, 0.0, 0.3), False, 0.0, True, 0.0)
    assert not sup.tumbled
    for _ in range(10):
        sup.update(40.0, (0.8, 0.0, 0.3), False, 0.0, True, 0.0)
    assert sup.tumbled and sup.state == State.PRE_FLIGHT_NOT_PASSED and not sup.can_fly
    sup.update(40.0, (0.0, 0.0, 0.0), False, 0.0, True, 0.0)  # free fall resets the clock
    sup.update(40.0, (0.0, 0.0, -1.0), False, 0.0, True, 0.0)
    assert not sup.tumbled  # upside down needs > 100 ms
    for _ in range(4):
        sup.update(40.0, (0.0, 0.0, -1.0), False, 0.0, True, 0.0)
    assert sup.tumbled

    m = mock_factory(speed="stepped", seed=28, controller=3)
    cf = cflib_connect(m)
    m.advance(0.2)
    m.read(lambda v: v.supervisor._goto(State.CRASHED))
    assert wait_until(lambda: cf.supervisor.is_crashed)
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.4, 0), 0.5)
    assert m.read(lambda v: v.pwm) == [0, 0, 0, 0]  # crashed: motors stay off
    cf.supervisor.send_crash_recovery_request()
    m.advance(0.2)  # recovered, re-armed; the still-fresh position setpoint may fly it again
    assert m.read(lambda v: v.supervisor.state.name) in ("PRE_FLIGHT_PASSED", "READY_TO_FLY",
                                                          "FLYING")
    assert wait_until(lambda: not cf.supervisor.is_crashed)


def test_emergency_stop_watchdog(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=29, controller=3)
    cf = cflib_connect(m)
    for _ in range(10):  # kicked every 100 ms: keeps flying
        cf.supervisor.send_emergency_stop_watchdog()
        cf.commander.send_position_setpoint(0, 0, 0.4, 0)
        m.advance(0.1)
    assert m.read(lambda v: v.supervisor.state.name) == "FLYING"
    _stream(m, lambda: cf.commander.send_position_setpoint(0, 0, 0.4, 0), 1.2)  # no more kicks
    assert m.read(lambda v: v.supervisor.state.name) == "LOCKED"


def test_linear_go_to_moves_at_constant_speed(mock_factory, cflib_connect):
    m = mock_factory(speed="stepped", seed=31, controller=3)
    cf = cflib_connect(m)
    cf.high_level_commander.takeoff(0.5, 1.5)
    m.advance(3.0)
    cf.high_level_commander.go_to(1.0, 0.0, 0.5, 0.0, 2.0, linear=True)
    m.advance(0.5)
    sp1 = m.read(lambda v: v.commander.setpoint.position[0])
    m.advance(0.5)
    sp2 = m.read(lambda v: v.commander.setpoint.position[0])
    assert sp1 == pytest.approx(0.25, abs=0.02) and sp2 == pytest.approx(0.5, abs=0.02)
    assert m.read(lambda v: v.commander.setpoint.velocity[0]) == pytest.approx(0.5, abs=0.01)
