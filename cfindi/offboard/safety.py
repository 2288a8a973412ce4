"""Offboard safety: command limits and the failsafe state machine (pure, injected clock).

Failsafe sequence (link loss, stale telemetry, geofence breach): **HOVER** (the vehicle's onboard
position loop holds ``hold_pos``; the host stops closing the loop) for ``hover_s`` -> **LAND**
(the hold point descends at ``land_speed``) -> **STOPPED** (motors off) when the altitude is below
``stop_height`` or the landing time is used up. **ESTOP** (requested, or a measured tilt beyond
``tilt_abort``: the vehicle is tumbling) wins over everything and is absorbing.

``safety_step(state, inputs, cfg) -> state`` has no side effects and no clock of its own: the
offboard loop passes ``now`` (so tests drive it with a fake clock).
NED world: altitude = -z; the ground is at z = ``ground_z``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from cfindi.errors import ConfigError


class Mode(str, Enum):
    NOMINAL = "nominal"
    HOVER = "hover"
    LAND = "land"
    STOPPED = "stopped"
    ESTOP = "estop"


@dataclass(frozen=True)
class SafetyConfig:
    """Limits [SI, NED]. ``fence_min``/``fence_max``: geofence box corners [m] (NED)."""

    tilt_max: float = math.radians(20.0)  #: commanded roll/pitch clamp [rad]
    tilt_abort: float = math.radians(60.0)  #: measured tilt that triggers ESTOP [rad]
    thrust_min: float = 0.0  #: collective thrust clamp [N]
    thrust_max: float = 0.45  #: [N] (cf21: 4 x 0.12 N full scale, keep margin)
    fence_min: tuple[float, float, float] = (-2.0, -2.0, -2.0)
    fence_max: tuple[float, float, float] = (2.0, 2.0, 0.5)
    fence_margin: float = 0.1  #: the hold point is pulled this far inside the fence [m]
    stale_s: float = 0.3  #: telemetry older than this is stale [s] (30 missed 100 Hz samples;
    #: below the firmware's 500 ms level-out; loaded hosts show 100-250 ms delivery gaps)
    hover_s: float = 1.0  #: time in HOVER before LAND [s]
    land_speed: float = 0.3  #: descent rate in LAND [m/s]
    stop_height: float = 0.05  #: altitude below which LAND ends in STOPPED [m]
    ground_z: float = 0.0  #: NED z of the ground [m]

    def __post_init__(self) -> None:
        vals = [self.tilt_max, self.tilt_abort, self.thrust_min, self.thrust_max, self.stale_s,
                self.hover_s, self.land_speed, self.stop_height, *self.fence_min, *self.fence_max]
        if not all(math.isfinite(v) for v in vals):
            raise ConfigError("safety limits must be finite numbers")
        if not 0 < self.tilt_max < self.tilt_abort <= math.pi:
            raise ConfigError("need 0 < tilt_max < tilt_abort <= pi")
        if not 0 <= self.thrust_min < self.thrust_max:
            raise ConfigError("need 0 <= thrust_min < thrust_max")
        if any(a >= b for a, b in zip(self.fence_min, self.fence_max)):
            raise ConfigError("geofence: fence_min must be below fence_max on every axis")
        if self.stale_s <= 0 or self.hover_s < 0 or self.land_speed <= 0:
            raise ConfigError("stale_s, land_speed must be > 0 and hover_s >= 0")


@dataclass(frozen=True)
class SafetyInputs:
    """What the loop knows at ``now`` [s]: position NED [m] (None if never received), measured
    tilt [rad], telemetry age [s], link up, emergency stop requested."""

    now: float
    pos: NDArray[np.float64] | None
    tilt: float
    telemetry_age: float
    link_ok: bool = True
    estop: bool = False
    #: the offboard loop's rate stayed below its limit (cfindi.offboard.pacing): failsafe
    loop_slow: bool = False


@dataclass(frozen=True)
class SafetyState:
    mode: Mode = Mode.NOMINAL
    since: float = 0.0
    reason: str = ""
    hold_pos: tuple[float, float, float] | None = None
    events: tuple[tuple[float, str, str], ...] = field(default_factory=tuple)  #: (t, mode, reason)

    def _to(self, mode: Mode, now: float, reason: str, **kw: object) -> SafetyState:
        return replace(self, mode=mode, since=now, reason=reason,
                       events=self.events + ((now, mode.value, reason),), **kw)


def inside_fence(pos: NDArray[np.float64], cfg: SafetyConfig) -> bool:
    """Position NED [m] within the geofence box (bounds included; NaN is outside)."""
    return all(lo <= p <= hi for p, lo, hi in zip(np.asarray(pos, float).tolist(),
                                                   cfg.fence_min, cfg.fence_max))


def clamp_to_fence(pos: NDArray[np.float64], cfg: SafetyConfig) -> NDArray[np.float64]:
    lo = np.asarray(cfg.fence_min) + cfg.fence_margin
    hi = np.asarray(cfg.fence_max) - cfg.fence_margin
    return np.clip(pos, np.minimum(lo, hi), np.maximum(lo, hi))


def safety_step(state: SafetyState, inp: SafetyInputs, cfg: SafetyConfig) -> SafetyState:
    """Advance the failsafe state machine by one loop step."""
    now = inp.now
    if state.mode == Mode.ESTOP:
        return state
    if inp.estop:
        return state._to(Mode.ESTOP, now, "emergency stop requested")
    if math.isfinite(inp.tilt) and inp.tilt > cfg.tilt_abort and state.mode != Mode.STOPPED:
        return state._to(Mode.ESTOP, now, f"tilt {math.degrees(inp.tilt):.0f} deg > abort limit")
    if state.mode == Mode.STOPPED:
        return state
    pos = None if inp.pos is None else np.asarray(inp.pos, float)
    if state.mode == Mode.NOMINAL:
        reason = ""
        if not inp.link_ok:
            reason = "link lost"
        elif not inp.telemetry_age <= cfg.stale_s:
            reason = f"stale telemetry ({inp.telemetry_age * 1000:.0f} ms)"
        elif inp.loop_slow:
            reason = "offboard loop too slow (scheduled late)"
        elif pos is not None and not inside_fence(pos, cfg):
            reason = "geofence breach at " + ", ".join(f"{v:.2f}" for v in pos)
        if reason:
            if pos is None:
                return state._to(Mode.STOPPED, now, reason + " before any position was known")
            hold = clamp_to_fence(pos, cfg)
            return state._to(Mode.HOVER, now, reason, hold_pos=tuple(float(v) for v in hold))
        return state
    if not inp.link_ok and "link lost" not in state.reason:  # record it during a failsafe too
        state = replace(state, reason=f"{state.reason}; link lost",
                        events=state.events + ((now, state.mode.value, "link lost"),))
    if state.mode == Mode.HOVER:
        if now - state.since >= cfg.hover_s:
            return state._to(Mode.LAND, now, state.reason)
        return state
    # LAND: the hold point descends; stop when low enough or when the descent time is used up
    assert state.hold_pos is not None
    alt0 = cfg.ground_z - state.hold_pos[2]
    t_land = max(alt0, 0.0) / cfg.land_speed + 1.0
    fresh = pos is not None and inp.link_ok and inp.telemetry_age <= cfg.stale_s
    if (fresh and cfg.ground_z - pos[2] < cfg.stop_height) or now - state.since >= t_land:
        return state._to(Mode.STOPPED, now, state.reason)
    return state


def land_target(state: SafetyState, now: float, cfg: SafetyConfig) -> tuple[float, float, float]:
    """Hold point for HOVER / LAND at ``now`` (LAND: descending at ``land_speed``) [m NED]."""
    assert state.hold_pos is not None
    x, y, z = state.hold_pos
    if state.mode == Mode.LAND:
        z = min(cfg.ground_z, z + cfg.land_speed * max(0.0, now - state.since))
    return (x, y, z)


def limit_command(roll: float, pitch: float, thrust: float, cfg: SafetyConfig) -> tuple[float, float, float]:
    """Clamp a commanded attitude [rad] and collective thrust [N]; the tilt (angle between body z
    and vertical) is limited to ``tilt_max`` keeping the roll/pitch ratio. NaN -> level, min thrust."""
    if not (math.isfinite(roll) and math.isfinite(pitch) and math.isfinite(thrust)):
        return 0.0, 0.0, cfg.thrust_min
    tilt = math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))
    if tilt > cfg.tilt_max:
        s = cfg.tilt_max / tilt
        roll, pitch = roll * s, pitch * s
    return roll, pitch, min(max(thrust, cfg.thrust_min), cfg.thrust_max)
