"""Failsafe state machine with an injected clock: hover -> land -> stop; estop wins."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.offboard.safety import (Mode, SafetyConfig, SafetyInputs, SafetyState, hold_point,
                                    land_target, limit_command, offboard_heading_error,
                                    safety_step, stopping_point)

CFG = SafetyConfig(hover_s=1.0, land_speed=0.5, stale_s=0.1)
HOVER_POS = np.array([0.0, 0.0, -1.0])


def run(inputs):
    s = SafetyState()
    for inp in inputs:
        s = safety_step(s, inp, CFG)
    return s


def ok(t, pos=HOVER_POS, **kw):
    return SafetyInputs(now=t, pos=pos, tilt=0.0, telemetry_age=0.01, **kw)


def test_nominal_stays_nominal():
    assert run([ok(0.01 * k) for k in range(300)]).mode == Mode.NOMINAL


def test_stale_telemetry_hovers_then_lands_then_stops():
    s = SafetyState()
    s = safety_step(s, ok(0.0), CFG)
    s = safety_step(s, SafetyInputs(0.5, HOVER_POS, 0.0, telemetry_age=0.2), CFG)
    assert s.mode == Mode.HOVER and "stale" in s.reason and s.hold_pos == (0.0, 0.0, -1.0)
    s = safety_step(s, SafetyInputs(1.4, HOVER_POS, 0.0, telemetry_age=1.1), CFG)
    assert s.mode == Mode.HOVER
    s = safety_step(s, SafetyInputs(1.5, HOVER_POS, 0.0, telemetry_age=1.2), CFG)
    assert s.mode == Mode.LAND
    # the hold point descends at land_speed: 1 m at 0.5 m/s -> ground after 2 s
    assert land_target(s, 2.5, CFG)[2] == pytest.approx(-0.5)
    assert land_target(s, 9.0, CFG)[2] == 0.0
    s = safety_step(s, SafetyInputs(1.5 + 2.0 + 0.99, HOVER_POS, 0.0, telemetry_age=9), CFG)
    assert s.mode == Mode.LAND
    s = safety_step(s, SafetyInputs(1.5 + 3.0, HOVER_POS, 0.0, telemetry_age=9), CFG)
    assert s.mode == Mode.STOPPED
    assert [e[1] for e in s.events] == ["hover", "land", "stopped"]


def test_landing_ends_early_when_fresh_altitude_is_low():
    s = run([ok(0.0), ok(0.1, link_ok=False), ok(1.2)])
    assert s.mode == Mode.LAND and s.reason == "link lost"
    s = safety_step(s, ok(1.3, pos=np.array([0.0, 0.0, -0.03])), CFG)
    assert s.mode == Mode.STOPPED


def test_geofence_breach_holds_inside_the_fence():
    s = run([ok(0.0), ok(0.01, pos=np.array([2.3, 0.0, -1.0]))])
    assert s.mode == Mode.HOVER and "geofence" in s.reason
    assert s.hold_pos[0] == pytest.approx(CFG.fence_max[0] - CFG.fence_margin)


def test_estop_wins_over_every_mode_and_is_absorbing():
    for pre in ([ok(0.0)], [ok(0.0), ok(0.1, link_ok=False)],
                [ok(0.0), ok(0.1, link_ok=False), ok(1.2)]):
        s = run(pre + [ok(2.0, estop=True), ok(3.0)])
        assert s.mode == Mode.ESTOP


def test_measured_tumble_triggers_estop():
    s = run([ok(0.0), SafetyInputs(0.01, HOVER_POS, math.radians(80), 0.01)])
    assert s.mode == Mode.ESTOP and "tilt" in s.reason


def test_no_position_ever_means_stop_not_hover():
    s = run([SafetyInputs(0.0, None, 0.0, telemetry_age=math.inf)])
    assert s.mode == Mode.STOPPED


def test_command_limits_keep_direction_and_clamp_thrust():
    r, p, t = limit_command(math.radians(30), math.radians(30), 1.0, CFG)
    tilt = math.acos(math.cos(r) * math.cos(p))
    assert tilt == pytest.approx(CFG.tilt_max, rel=0.02) and r == pytest.approx(p)
    assert t == CFG.thrust_max
    # a non-finite command has no clamped value (it used to become "level, minimum thrust":
    # a fall from altitude); the controller holds its last command, then the failsafe hovers
    for bad in ((math.nan, 0.0, 0.3), (0.0, math.inf, 0.3), (0.0, 0.0, math.nan)):
        assert limit_command(*bad, CFG) is None


def test_invalid_config_is_refused():
    with pytest.raises(ConfigError):
        SafetyConfig(fence_min=(0, 0, 0), fence_max=(1, -1, 1))
    with pytest.raises(ConfigError):
        SafetyConfig(thrust_max=float("nan"))


def test_stopping_point_is_latency_plus_braking_distance():
    v = np.array([1.0, -0.5, 0.0])
    stop = stopping_point(HOVER_POS, v, CFG)
    a = 9.81 * math.tan(CFG.brake_tilt)
    assert stop[0] == pytest.approx(1.0 * CFG.brake_latency + 1.0 / (2 * a))
    assert stop[1] == pytest.approx(-(0.5 * CFG.brake_latency + 0.25 / (2 * a)))
    assert stop[2] == HOVER_POS[2]
    assert np.array_equal(stopping_point(HOVER_POS, None, CFG), HOVER_POS)


def test_fence_acts_on_the_predicted_stop_before_the_breach():
    """Regression (issue 13 item 1): the fence acted only once the vehicle was outside."""
    cfg = SafetyConfig(fence_min=(-0.4, -0.4, -1.0), fence_max=(0.4, 0.4, 0.5))
    pos, vel = np.array([0.1, 0.0, -0.5]), np.array([0.8, 0.0, 0.0])  # inside, moving out
    s = safety_step(SafetyState(), ok(0.0, pos=pos, vel=vel), cfg)
    assert s.mode == Mode.HOVER and "predicted stop" in s.reason
    assert s.hold_pos[0] == pytest.approx(0.4 - cfg.fence_margin)  # brake: hold inside
    slow = safety_step(SafetyState(), ok(0.0, pos=pos, vel=vel / 8), cfg)
    assert slow.mode == Mode.NOMINAL  # 0.1 m/s stops well inside
    away = safety_step(SafetyState(), ok(0.0, pos=np.array([0.35, 0.0, -0.5]), vel=-vel), cfg)
    assert away.mode == Mode.NOMINAL  # near the fence but moving away from it


def test_a_landing_descent_is_not_a_predicted_breach():
    """Regression: a vehicle descending onto the ground had its stopping point predicted below
    the ground and outside a fence whose floor is the ground (seen flying a swarm landing)."""
    cfg = SafetyConfig(fence_min=(-2.0, -2.0, -2.0), fence_max=(2.0, 2.0, 0.05))
    pos, vel = np.array([0.0, 0.0, -0.10]), np.array([0.0, 0.0, 0.6])  # 10 cm up, 0.6 m/s down
    assert stopping_point(pos, vel, cfg)[2] == pytest.approx(cfg.ground_z)
    assert safety_step(SafetyState(), ok(0.0, pos=pos, vel=vel), cfg).mode == Mode.NOMINAL
    up = stopping_point(np.array([0.0, 0.0, -1.5]), np.array([0.0, 0.0, -1.0]), cfg)
    assert up[2] < -1.5 - 0.3  # a climb is still predicted (the ceiling is checked)


def test_reference_outside_the_fence_is_a_failsafe_before_the_vehicle_moves():
    s = safety_step(SafetyState(), ok(0.0, ref=np.array([3.0, 0.0, -1.0])), CFG)
    assert s.mode == Mode.HOVER and "reference" in s.reason
    assert s.hold_pos == tuple(HOVER_POS)


def test_failsafe_holds_the_current_heading():
    """Regression (issue 13 item 3): HOVER / LAND forced heading 0."""
    s = run([ok(0.0), ok(0.1, link_ok=False, yaw=1.2)])
    assert s.mode == Mode.HOVER and s.hold_yaw == pytest.approx(1.2)
    s = safety_step(s, ok(1.2, yaw=0.3), CFG)
    assert s.mode == Mode.LAND and s.hold_yaw == pytest.approx(1.2)


def test_non_finite_command_hovers():
    s = run([ok(0.0), ok(0.01, command_ok=False)])
    assert s.mode == Mode.HOVER and "not finite" in s.reason


def test_hold_point_never_extends_a_descent():
    hp = hold_point(np.array([0.0, 0.0, -0.2]), np.array([0.0, 0.0, 0.5]), CFG)
    assert hp[2] == pytest.approx(-0.2)


def test_failsafe_state_without_hold_point_is_refused():
    with pytest.raises(ConfigError, match="hold point"):
        SafetyState(mode=Mode.HOVER)
    with pytest.raises(ConfigError, match="hold point"):
        land_target(SafetyState(), 0.0, CFG)


def test_offboard_heading_other_than_zero_is_explained():
    assert offboard_heading_error(None) == "" and offboard_heading_error(0.0) == ""
    assert "onboard" in offboard_heading_error(math.pi / 2)


def test_failsafe_on_the_ground_keeps_the_motors_off():
    """A failsafe before take-off used to HOVER: a position setpoint at the ground point, on
    which the onboard loop spins the motors up; on the ground it stops instead."""
    s = run([ok(0.0, on_ground=True), ok(0.1, on_ground=True, link_ok=False)])
    assert s.mode == Mode.STOPPED and "on the ground" in s.reason
