"""Failsafe behaviour that mutation testing (cosmic-ray on cfindi/offboard/safety.py,
docs/lockstep.md) showed no test checked: a link lost during a failsafe is recorded, STOPPED is
absorbing, the default descent rate, immutable limits and states, the stale-telemetry message."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cfindi.offboard.safety import (Mode, SafetyConfig, SafetyInputs, SafetyState, land_target,
                                    safety_step)

POS = np.array([0.0, 0.0, -1.0])


def _inp(t: float, **kw) -> SafetyInputs:
    kw.setdefault("telemetry_age", 0.01)
    return SafetyInputs(now=t, pos=kw.pop("pos", POS), tilt=0.0, **kw)


def test_a_link_lost_during_the_failsafe_is_recorded_once():
    cfg = SafetyConfig()
    s = safety_step(SafetyState(), _inp(0.0, telemetry_age=1.0), cfg)
    assert s.mode == Mode.HOVER and s.reason.startswith("stale telemetry")
    s = safety_step(s, _inp(0.1, link_ok=False), cfg)
    assert s.mode == Mode.HOVER and s.reason.endswith("; link lost")
    assert s.events[-1] == (0.1, "hover", "link lost") and len(s.events) == 2
    s = safety_step(s, _inp(0.2, link_ok=False), cfg)
    assert len(s.events) == 2 and s.reason.count("link lost") == 1


def test_stopped_is_absorbing():
    cfg = SafetyConfig(hover_s=0.0)
    s = safety_step(SafetyState(), _inp(0.0, link_ok=False), cfg)
    s = safety_step(s, _inp(0.1, link_ok=False), cfg)  # LAND
    s = safety_step(s, _inp(0.2, pos=np.array([0.0, 0.0, -0.01])), cfg)
    assert s.mode == Mode.STOPPED
    n = len(s.events)
    for t in (*(0.3 + 0.01 * k for k in range(50)), 100.0):  # the link back, the vehicle
        s = safety_step(s, _inp(t, pos=np.array([9.0, 0.0, -1.0])), cfg)  # moved, fence left
        s = safety_step(s, _inp(t + 0.005, pos=np.array([0.0, 0.0, 0.0])), cfg)  # on the ground
    assert s.mode == Mode.STOPPED and len(s.events) == n


def test_default_landing_descends_at_0_3_m_per_s():
    cfg = SafetyConfig()
    s = safety_step(SafetyState(), _inp(0.0, link_ok=False), cfg)
    s = safety_step(s, _inp(cfg.hover_s, link_ok=False), cfg)
    assert s.mode == Mode.LAND
    z0 = land_target(s, s.since, cfg)[2]
    assert land_target(s, s.since + 1.0, cfg)[2] - z0 == pytest.approx(0.3)


def test_limits_and_states_are_immutable():
    with pytest.raises(dataclasses.FrozenInstanceError):
        SafetyConfig().tilt_max = 1.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        SafetyState().mode = Mode.ESTOP  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        _inp(0.0).now = 1.0  # type: ignore[misc]


def test_stale_message_says_the_age_in_ms():
    s = safety_step(SafetyState(), _inp(0.0, telemetry_age=2.0), SafetyConfig())
    assert s.reason == "stale telemetry (2000 ms)"


def _landing(cfg: SafetyConfig) -> SafetyState:
    """In LAND from a 1 m hover (link lost at t = 0, back at once)."""
    s = safety_step(SafetyState(), _inp(0.0, link_ok=False), cfg)
    s = safety_step(s, _inp(cfg.hover_s + 0.01), cfg)
    assert s.mode == Mode.LAND
    return s


def test_land_stops_on_fresh_low_altitude_only():
    cfg = SafetyConfig()
    s = _landing(cfg)
    s2 = safety_step(s, _inp(s.since + 0.1, pos=np.array([0.0, 0.0, -1.0])), cfg)
    assert s2.mode == Mode.LAND  # 1 m up, fresh telemetry: keep descending
    s2 = safety_step(s, _inp(s.since + 0.1, pos=np.array([0.0, 0.0, -0.03])), cfg)
    assert s2.mode == Mode.STOPPED  # 3 cm: motors off
    # a low position that is not fresh (stale, or the link down) does not stop the motors
    for kw in ({"telemetry_age": 1.0}, {"link_ok": False}):
        s2 = safety_step(s, _inp(s.since + 0.1, pos=np.array([0.0, 0.0, -0.01]), **kw), cfg)
        assert s2.mode == Mode.LAND, kw


@pytest.mark.parametrize("bad", [{"stale_s": -0.1}, {"land_speed": 0.0}, {"thrust_min": -0.5},
                                 {"hover_s": -1.0}])
def test_limits_that_cannot_be_flown_are_refused(bad):
    from cfindi.errors import ConfigError

    with pytest.raises(ConfigError):
        SafetyConfig(**bad)


def test_a_breach_holds_inside_the_fence_on_the_low_side_too():
    cfg = SafetyConfig(fence_min=(-1.0, -1.0, -2.0), fence_max=(1.0, 1.0, 0.5), fence_margin=0.1)
    s = safety_step(SafetyState(), _inp(0.0, pos=np.array([-1.2, 0.0, -1.0])), cfg)
    assert s.mode == Mode.HOVER and "geofence" in s.reason
    assert s.hold_pos == pytest.approx((-0.9, 0.0, -1.0))


def test_command_limits_scale_an_excess_tilt_to_the_limit_and_pass_small_ones():
    import math

    from cfindi.offboard.safety import limit_command

    cfg = SafetyConfig()
    r, p, t = limit_command(0.05, -0.02, 0.3, cfg)
    assert (r, p, t) == (0.05, -0.02, 0.3)  # inside the limits: unchanged
    r, p, _ = limit_command(0.6, 0.3, 0.3, cfg)
    tilt = math.acos(math.cos(r) * math.cos(p))
    assert tilt == pytest.approx(cfg.tilt_max, rel=0.02) and r / p == pytest.approx(2.0)


def test_tilt_limit_above_the_abort_tilt_is_refused():
    import math

    from cfindi.errors import ConfigError

    with pytest.raises(ConfigError):
        SafetyConfig(tilt_max=math.radians(70.0), tilt_abort=math.radians(60.0))


def test_landing_without_fresh_data_stops_when_its_time_is_used_up_not_before():
    cfg = SafetyConfig()  # 1 m up, 0.3 m/s: 1/0.3 + 1 = 4.33 s of LAND at most
    t0 = 100.0  # a failsafe late in a flight
    s = safety_step(SafetyState(), _inp(t0, link_ok=False), cfg)
    s = safety_step(s, _inp(t0 + cfg.hover_s, link_ok=False), cfg)
    assert s.mode == Mode.LAND
    late = safety_step(s, _inp(s.since + 4.2, link_ok=False), cfg)
    assert late.mode == Mode.LAND
    late = safety_step(s, _inp(s.since + 4.4, link_ok=False), cfg)
    assert late.mode == Mode.STOPPED


def test_an_absurd_tilt_command_is_limited_to_the_tilt_limit():
    import math

    from cfindi.offboard.safety import limit_command

    cfg = SafetyConfig()
    r, p, _ = limit_command(2.0, 0.0, 0.3, cfg)  # 115 deg of roll asked for
    assert r == pytest.approx(cfg.tilt_max) and p == 0.0
    assert math.degrees(r) == pytest.approx(20.0)


@pytest.mark.parametrize("bad", [{"land_speed": -0.3}, {"tilt_max": 1.0, "tilt_abort": 1.0}])
def test_more_unflyable_limits_are_refused(bad):
    from cfindi.errors import ConfigError

    with pytest.raises(ConfigError):
        SafetyConfig(**bad)


def test_hover_holds_still_and_land_descends_at_its_speed_late_in_a_flight():
    cfg = SafetyConfig()
    s = safety_step(SafetyState(), _inp(100.0, link_ok=False), cfg)
    assert s.mode == Mode.HOVER
    assert land_target(s, 100.9, cfg) == land_target(s, 100.0, cfg) == (0.0, 0.0, -1.0)
    s = safety_step(s, _inp(100.0 + cfg.hover_s, link_ok=False), cfg)
    assert land_target(s, s.since + 0.5, cfg)[2] == pytest.approx(-1.0 + 0.15)


def test_landing_time_is_scaled_to_the_altitude():
    cfg = SafetyConfig()  # from 0.5 m: 0.5/0.3 + 1 = 2.67 s
    s = safety_step(SafetyState(), _inp(0.0, link_ok=False, pos=np.array([0.0, 0.0, -0.5])), cfg)
    s = safety_step(s, _inp(cfg.hover_s, link_ok=False), cfg)
    assert safety_step(s, _inp(s.since + 2.6, link_ok=False), cfg).mode == Mode.LAND
    assert safety_step(s, _inp(s.since + 2.75, link_ok=False), cfg).mode == Mode.STOPPED


def test_a_vehicle_tipped_over_after_the_stop_stays_stopped():
    cfg = SafetyConfig(hover_s=0.0)
    s = safety_step(SafetyState(), _inp(0.0, link_ok=False), cfg)
    s = safety_step(s, _inp(0.1, link_ok=False), cfg)
    s = safety_step(s, _inp(0.2, pos=np.array([0.0, 0.0, -0.01])), cfg)
    assert s.mode == Mode.STOPPED
    s = safety_step(s, SafetyInputs(now=0.3, pos=np.zeros(3), tilt=3.0, telemetry_age=0.01), cfg)
    assert s.mode == Mode.STOPPED


@pytest.mark.parametrize("bad", [{"stale_s": 0.0}, {"thrust_min": 0.2, "thrust_max": 0.2},
                                 {"tilt_max": 0.0}])
def test_edge_limits_are_refused(bad):
    from cfindi.errors import ConfigError

    with pytest.raises(ConfigError):
        SafetyConfig(**bad)


def test_edge_limits_that_are_valid_are_accepted():
    import math

    SafetyConfig(thrust_min=0.1)
    SafetyConfig(tilt_abort=math.pi)
