"""A failsafe asked for from outside the loop (a swarm's separation monitor): the pure step
``external_failsafe`` and the public ``FlightController.request_failsafe`` on a real mock."""
from __future__ import annotations

import math
import time

import numpy as np

from cfindi import frames
from cfindi.link.setpoints import PositionSetpoint, StopSetpoint
from cfindi.offboard.safety import (Mode, SafetyConfig, SafetyInputs, SafetyState,
                                    external_failsafe, safety_step)

CFG = SafetyConfig(hover_s=1.0, land_speed=0.5, stale_s=0.1)


def test_airborne_request_hovers_at_the_position_with_its_heading_then_lands_and_stops():
    pos = np.array([0.2, -0.3, -1.0])
    s = external_failsafe(SafetyState(), 5.0, "swarm separation", pos, 0.7, False, CFG)
    assert s.mode == Mode.HOVER and s.reason == "swarm separation" and s.since == 5.0
    assert s.hold_pos == (0.2, -0.3, -1.0) and s.hold_yaw == 0.7
    assert s.events[-1] == (5.0, "hover", "swarm separation")
    # from here the ordinary sequence: HOVER for hover_s, LAND, STOPPED near the ground
    inp = dict(tilt=0.0, telemetry_age=0.01)
    s = safety_step(s, SafetyInputs(now=5.5, pos=pos, **inp), CFG)
    assert s.mode == Mode.HOVER
    s = safety_step(s, SafetyInputs(now=6.0, pos=pos, **inp), CFG)
    assert s.mode == Mode.LAND
    s = safety_step(s, SafetyInputs(now=8.0, pos=np.array([0.2, -0.3, -0.02]), **inp), CFG)
    assert s.mode == Mode.STOPPED


def test_hold_point_is_pulled_inside_the_fence_and_a_nan_heading_becomes_zero():
    outside = np.array([CFG.fence_max[0] + 1.0, 0.0, -1.0])
    s = external_failsafe(SafetyState(), 0.0, "r", outside, math.nan, False, CFG)
    assert s.mode == Mode.HOVER and s.hold_yaw == 0.0
    assert s.hold_pos[0] == CFG.fence_max[0] - CFG.fence_margin


def test_on_the_ground_or_without_a_position_the_motors_stay_off():
    on_ground = external_failsafe(SafetyState(), 1.0, "r", np.zeros(3), 0.0, True, CFG)
    assert on_ground.mode == Mode.STOPPED and "on the ground" in on_ground.reason
    unknown = external_failsafe(SafetyState(), 1.0, "r", None, 0.0, False, CFG)
    assert unknown.mode == Mode.STOPPED and "before any position" in unknown.reason
    nan = external_failsafe(SafetyState(), 1.0, "r", np.array([math.nan, 0, -1]), 0.0, False, CFG)
    assert nan.mode == Mode.STOPPED


def test_an_active_failsafe_is_not_replaced():
    for mode, kw in ((Mode.HOVER, {"hold_pos": (0.0, 0.0, -1.0)}), (Mode.LAND,
                     {"hold_pos": (0.0, 0.0, -1.0)}), (Mode.STOPPED, {}), (Mode.ESTOP, {})):
        s0 = SafetyState()._to(mode, 0.0, "earlier", **kw)
        assert external_failsafe(s0, 1.0, "later", np.zeros(3), 0.0, False, CFG) is s0


def test_controller_request_failsafe_on_a_real_mock(mock_factory):
    """Real cflib over UDP: airborne (as far as the controller knows) the request holds the
    estimated position and the next step sends it; a second request changes nothing."""
    from cfindi.link import Vehicle
    from cfindi.offboard.controller import STATE_VARS, FlightController
    from cfindi.offboard.reference import ReferenceTrack

    m = mock_factory(seed=3, start=(0.4, -0.2, 0.0))  # firmware world ENU
    v = Vehicle(m.uri, cache_dir=False).connect(10.0)
    try:
        stream = v.telemetry.subscribe(list(STATE_VARS), 50.0)
        assert stream.wait_next(0, 5.0) is not None
        ctrl = FlightController(v, stream, mode="onboard", reference=ReferenceTrack())
        modes = []
        ctrl.on_mode.connect(modes.append)
        now = time.monotonic()  # the controller's default clock
        assert ctrl.produce(now) is not None  # first step: the controller knows the estimate
        assert ctrl.safety.mode == Mode.NOMINAL
        assert ctrl.request_failsafe("swarm separation 0.2 m (a/b)", now)
        assert ctrl.safety.mode == Mode.HOVER and modes == [Mode.HOVER]
        hold = np.asarray(ctrl.safety.hold_pos)
        assert np.allclose(hold[:2], frames.enu_to_ned((0.4, -0.2, 0.0))[:2], atol=0.05)
        sp = ctrl.produce(now + 0.01)
        assert isinstance(sp, PositionSetpoint) and np.allclose(sp.pos, hold)
        assert not ctrl.request_failsafe("again", now + 0.02) and modes == [Mode.HOVER]
        ctrl2 = FlightController(v, stream, mode="onboard", reference=ReferenceTrack())
        ctrl2.ground_idle = True
        assert ctrl2.request_failsafe("swarm separation", now)
        assert ctrl2.safety.mode == Mode.STOPPED
        assert isinstance(ctrl2.produce(now + 0.01), StopSetpoint)
    finally:
        v.close()
