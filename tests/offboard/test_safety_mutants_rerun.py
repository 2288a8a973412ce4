"""Failsafe behaviour that the second mutation run on cfindi/offboard/safety.py (after
``external_failsafe`` was added; docs/lockstep.md, "Mutation check") showed no test checked: the
documented default limits acting as limits, the braking model's bounds, the exact edges the
docstrings promise (fence bounds included, "older than" stale_s, "below" stop_height), the
hold point's altitude taken from the altitude axis, and a clock that reads earlier than the
landing start never raising the hold point."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cfindi.errors import ConfigError
from cfindi.offboard.safety import (Mode, SafetyConfig, SafetyInputs, SafetyState, hold_point,
                                    inside_fence, land_target, offboard_heading_error,
                                    safety_step, stopping_point)

POS = np.array([0.0, 0.0, -1.0])


def _inp(t: float, **kw) -> SafetyInputs:
    kw.setdefault("telemetry_age", 0.01)
    kw.setdefault("tilt", 0.0)
    return SafetyInputs(now=t, pos=kw.pop("pos", POS), **kw)


def test_default_tumble_abort_is_60_degrees():
    cfg = SafetyConfig()
    assert safety_step(SafetyState(), _inp(0.0, tilt=math.radians(59.5)), cfg).mode == Mode.NOMINAL
    assert safety_step(SafetyState(), _inp(0.0, tilt=math.radians(60.5)), cfg).mode == Mode.ESTOP


@pytest.mark.parametrize("axis", [0, 1])
def test_default_fence_is_the_documented_4_m_box(axis):
    """fence_min/max default to +-2 m horizontally: 1.9 m out is flown, 2.1 m out is a breach."""
    cfg = SafetyConfig()
    for sign in (1.0, -1.0):
        pos = POS.copy()
        pos[axis] = sign * 1.9
        assert safety_step(SafetyState(), _inp(0.0, pos=pos), cfg).mode == Mode.NOMINAL
        pos[axis] = sign * 2.1
        s = safety_step(SafetyState(), _inp(0.0, pos=pos), cfg)
        assert s.mode == Mode.HOVER and "geofence breach" in s.reason
        assert s.hold_pos[axis] == pytest.approx(sign * (2.0 - cfg.fence_margin))


def test_default_fence_ceiling_is_2_m_up_and_its_floor_0_5_m_below_the_ground():
    cfg = SafetyConfig()
    for z, mode in ((-1.9, Mode.NOMINAL), (-2.1, Mode.HOVER), (0.45, Mode.NOMINAL),
                    (0.55, Mode.HOVER)):
        pos = np.array([0.0, 0.0, z])
        assert safety_step(SafetyState(), _inp(0.0, pos=pos), cfg).mode == mode, z


def test_default_braking_stops_0_59_m_after_the_decision_at_1_m_per_s():
    """brake_tilt defaults to the firmware's posCtrlIndi.pq_clamping (10 deg): a = g tan(10 deg)
    = 1.73 m/s^2; with 0.3 s latency the stop at 1 m/s is 0.3 + 1 / (2 a) = 0.59 m ahead."""
    cfg = SafetyConfig()
    assert cfg.brake_accel == pytest.approx(1.730, abs=1e-3)
    stop = stopping_point(POS, np.array([1.0, 0.0, 0.0]), cfg)
    assert stop[0] == pytest.approx(0.589, abs=1e-3)


def test_default_hover_lasts_one_second_before_the_landing():
    cfg = SafetyConfig()
    s = safety_step(SafetyState(), _inp(10.0, link_ok=False), cfg)
    assert safety_step(s, _inp(10.9, link_ok=False), cfg).mode == Mode.HOVER
    assert safety_step(s, _inp(11.0, link_ok=False), cfg).mode == Mode.LAND


@pytest.mark.parametrize("bad", [
    {"tilt_max": -0.1}, {"thrust_min": 0.3, "thrust_max": 0.2},
    {"brake_tilt": 0.0}, {"brake_tilt": -0.1}, {"brake_tilt": math.radians(45)},
    {"brake_tilt": math.radians(45.5)}, {"brake_latency": -0.1}, {"brake_latency": 2.5},
    {"speed_max": 0.0}, {"speed_max": -0.5}, {"speed_max": 5.5}, {"fence_margin": -0.01},
    {"fence_min": (0.0, 0.0, 0.0), "fence_max": (1.0, 0.0, 1.0)}])
def test_braking_and_speed_limits_outside_their_range_are_refused(bad):
    with pytest.raises(ConfigError):
        SafetyConfig(**bad)


@pytest.mark.parametrize("good", [
    {"brake_tilt": math.radians(44.5)}, {"brake_latency": 0.0}, {"brake_latency": 2.0},
    {"speed_max": 4.5}, {"speed_max": 5.0}, {"fence_margin": 0.0}])
def test_braking_and_speed_limits_at_their_edges_are_accepted(good):
    cfg = SafetyConfig(**good)
    assert all(getattr(cfg, k) == v for k, v in good.items())


def test_fence_bounds_are_inside():
    cfg = SafetyConfig(fence_min=(-1.0, -1.0, -2.0), fence_max=(1.0, 1.0, 0.5))
    for p in ((1.0, 0.0, -1.0), (0.0, 1.0, -1.0), (-1.0, -1.0, -2.0), (0.0, 0.0, 0.5)):
        assert inside_fence(np.array(p), cfg), p
    assert not inside_fence(np.array([1.0 + 1e-9, 0.0, -1.0]), cfg)


def test_telemetry_exactly_stale_s_old_is_still_fresh():
    cfg = SafetyConfig(stale_s=0.25)  # exact in binary
    assert safety_step(SafetyState(), _inp(0.0, telemetry_age=0.25), cfg).mode == Mode.NOMINAL
    assert safety_step(SafetyState(), _inp(0.0, telemetry_age=0.2500001), cfg).mode == Mode.HOVER


def test_a_tilt_exactly_at_the_abort_limit_is_not_a_tumble():
    cfg = SafetyConfig(tilt_abort=1.0)
    assert safety_step(SafetyState(), _inp(0.0, tilt=1.0), cfg).mode == Mode.NOMINAL
    assert safety_step(SafetyState(), _inp(0.0, tilt=1.0 + 1e-9), cfg).mode == Mode.ESTOP


def test_during_the_landing_data_exactly_stale_s_old_is_fresh_enough_to_stop():
    cfg = SafetyConfig(hover_s=0.0, stale_s=0.25)
    s = safety_step(SafetyState(), _inp(0.0, link_ok=False), cfg)
    s = safety_step(s, _inp(0.1, link_ok=False), cfg)
    low = np.array([0.0, 0.0, -0.01])
    assert safety_step(s, _inp(0.2, pos=low, telemetry_age=0.25), cfg).mode == Mode.STOPPED
    assert safety_step(s, _inp(0.2, pos=low, telemetry_age=0.2500001), cfg).mode == Mode.LAND


def test_a_hold_point_below_the_ground_still_lands_for_one_second_without_fresh_data():
    """An estimate below the ground (fence floor +0.5 m) gives a hold point under the ground:
    without fresh data the landing time-out is still the 1 s minimum, not an instant stop."""
    cfg = SafetyConfig(hover_s=0.0)
    s = safety_step(SafetyState(), _inp(0.0, link_ok=False, pos=np.array([0.0, 0.0, 0.2])), cfg)
    s = safety_step(s, _inp(0.0, link_ok=False), cfg)
    assert s.mode == Mode.LAND and s.hold_pos[2] == pytest.approx(0.2)
    assert safety_step(s, _inp(0.9, link_ok=False), cfg).mode == Mode.LAND
    assert safety_step(s, _inp(1.0, link_ok=False), cfg).mode == Mode.STOPPED


def test_an_offboard_heading_of_half_a_radian_is_refused():
    assert "onboard" in offboard_heading_error(0.5)
    assert "onboard" in offboard_heading_error(-0.01)
    assert offboard_heading_error(1e-7) == ""


def test_landing_goes_on_at_exactly_stop_height_and_stops_below_it():
    cfg = SafetyConfig(hover_s=0.0, stop_height=0.25)
    s = safety_step(SafetyState(), _inp(0.0, link_ok=False), cfg)
    s = safety_step(s, _inp(0.1, link_ok=False), cfg)
    assert s.mode == Mode.LAND
    assert safety_step(s, _inp(0.2, pos=np.array([0.0, 0.0, -0.25])), cfg).mode == Mode.LAND
    assert safety_step(s, _inp(0.2, pos=np.array([0.0, 0.0, -0.24])), cfg).mode == Mode.STOPPED


def test_a_descent_anywhere_in_the_room_is_not_a_predicted_breach():
    """The ground cap of the predicted stop uses the altitude, whatever the horizontal position
    (a descent at y = 0.8 m was predicted below a ground-level fence floor by a mutant)."""
    cfg = SafetyConfig(fence_min=(-2.0, -2.0, -2.0), fence_max=(2.0, 2.0, 0.05))
    pos, vel = np.array([0.5, 0.8, -0.10]), np.array([0.0, 0.0, 0.6])
    assert stopping_point(pos, vel, cfg)[2] == pytest.approx(cfg.ground_z)
    assert safety_step(SafetyState(), _inp(0.0, pos=pos, vel=vel), cfg).mode == Mode.NOMINAL


def test_hold_point_altitude_is_the_current_altitude_wherever_the_vehicle_is():
    cfg = SafetyConfig()
    for y in (-1.5, 1.5):
        hp = hold_point(np.array([0.3, y, -1.0]), np.zeros(3), cfg)
        assert hp == pytest.approx((0.3, y, -1.0))


def test_unknown_heading_at_a_failsafe_holds_heading_zero():
    """A NaN heading (no attitude yet) holds 0, the heading offboard flies; a failsafe state made
    directly without a heading holds 0 as well."""
    s = safety_step(SafetyState(), _inp(0.0, link_ok=False, yaw=math.nan), SafetyConfig())
    assert s.mode == Mode.HOVER and s.hold_yaw == 0.0
    assert SafetyState(mode=Mode.HOVER, hold_pos=(0.0, 0.0, -1.0)).hold_yaw == 0.0


def test_a_clock_reading_before_the_landing_start_never_raises_the_hold_point():
    cfg = SafetyConfig(hover_s=0.0)
    s = safety_step(SafetyState(), _inp(5.0, link_ok=False), cfg)
    s = safety_step(s, _inp(5.0, link_ok=False), cfg)
    assert s.mode == Mode.LAND and s.since == 5.0
    assert land_target(s, 4.5, cfg) == land_target(s, 5.0, cfg) == (0.0, 0.0, -1.0)
