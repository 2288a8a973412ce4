"""Offboard safety: command limits and the failsafe state machine (pure, injected clock).

Failsafe sequence (link loss, stale telemetry, geofence, a non-finite controller output):
**HOVER** (the vehicle's onboard position loop holds ``hold_pos`` at heading ``hold_yaw``, the
heading it had; the host stops closing the loop) for ``hover_s`` -> **LAND** (the hold point
descends at ``land_speed``) -> **STOPPED** (motors off) when the altitude is below
``stop_height`` or the landing time is used up. **ESTOP** (requested, or a measured tilt beyond
``tilt_abort``: the vehicle is tumbling) wins over everything and is absorbing.

The geofence is predictive: it acts on the *stopping point* (:func:`stopping_point`: position
+ velocity x ``brake_latency`` + the braking distance at the deceleration the onboard position
loop achieves at its tilt limit ``brake_tilt``), and on a reference that leaves the fence. The
hold point of every failsafe is that stopping point pulled ``fence_margin`` inside the fence,
so the onboard loop brakes at once instead of flying past a hold point behind it.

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

GRAVITY = 9.81  #: [m/s^2] (the firmware's outer loop uses 9.81, firmware-indi.md 2.1)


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
    #: tilt the braking (onboard position loop) reaches [rad]: the firmware's
    #: ``posCtrlIndi.pq_clamping`` default, 10 deg (firmware-indi.md 2.2)
    brake_tilt: float = math.radians(10.0)
    #: from the fence decision to full deceleration [s]: telemetry age + one loop period +
    #: the onboard attitude response (ctrlINDI.ref_err 5/s: ~0.2 s); a chosen bound, checked
    #: on the mock: at 1 m/s the vehicle stops at the hold point, 0.1 m inside the fence
    #: (docs/link-missions.md, "Geofence")
    brake_latency: float = 0.3
    #: approach speed the predictive fence is designed and tested for [m/s] (stops within
    #: 0.1 m past the fence up to it); at 1 m/s the predicted stopping distance is 0.59 m
    speed_max: float = 1.0
    stale_s: float = 0.3  #: telemetry older than this is stale [s] (30 missed 100 Hz samples;
    #: below the firmware's 500 ms level-out; loaded hosts show 100-250 ms delivery gaps)
    hover_s: float = 1.0  #: time in HOVER before LAND [s]
    land_speed: float = 0.3  #: descent rate in LAND [m/s]
    stop_height: float = 0.05  #: altitude below which LAND ends in STOPPED [m]
    ground_z: float = 0.0  #: NED z of the ground [m]

    def __post_init__(self) -> None:
        vals = [self.tilt_max, self.tilt_abort, self.thrust_min, self.thrust_max, self.stale_s,
                self.hover_s, self.land_speed, self.stop_height, *self.fence_min, *self.fence_max,
                self.fence_margin, self.brake_tilt, self.brake_latency, self.speed_max]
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
        if not (0 < self.brake_tilt < math.radians(45) and 0 <= self.brake_latency <= 2.0
                and 0 < self.speed_max <= 5.0 and self.fence_margin >= 0):
            raise ConfigError("need 0 < brake_tilt < 45 deg, 0 <= brake_latency <= 2 s, "
                              "0 < speed_max <= 5 m/s, fence_margin >= 0")

    @property
    def brake_accel(self) -> float:
        """Deceleration of the onboard braking [m/s^2]: g tan(brake_tilt)."""
        return GRAVITY * math.tan(self.brake_tilt)


@dataclass(frozen=True)
class SafetyInputs:
    """What the loop knows at ``now`` [s]: position NED [m] (None if never received), measured
    tilt [rad], telemetry age [s], link up, emergency stop requested; velocity NED [m/s] and
    heading [rad NED] (None / NaN: unknown), the reference position being flown (None: none)
    and whether the controller's last output was finite (``command_ok``)."""

    now: float
    pos: NDArray[np.float64] | None
    tilt: float
    telemetry_age: float
    link_ok: bool = True
    estop: bool = False
    vel: NDArray[np.float64] | None = None
    yaw: float = math.nan
    ref: NDArray[np.float64] | None = None
    command_ok: bool = True
    on_ground: bool = False  #: motors off on the ground (before take-off / after landing)
    #: the offboard loop's rate stayed below its limit (cfindi.offboard.pacing): failsafe
    loop_slow: bool = False


@dataclass(frozen=True)
class SafetyState:
    mode: Mode = Mode.NOMINAL
    since: float = 0.0
    reason: str = ""
    hold_pos: tuple[float, float, float] | None = None
    hold_yaw: float = 0.0  #: heading held in HOVER / LAND [rad NED]
    events: tuple[tuple[float, str, str], ...] = field(default_factory=tuple)  #: (t, mode, reason)

    def __post_init__(self) -> None:
        if self.mode in (Mode.HOVER, Mode.LAND) and self.hold_pos is None:
            raise ConfigError(f"failsafe {self.mode.value} needs a hold point")

    def _to(self, mode: Mode, now: float, reason: str, **kw: object) -> SafetyState:
        return replace(self, mode=mode, since=now, reason=reason,
                       events=self.events + ((now, mode.value, reason),), **kw)


def inside_fence(pos: NDArray[np.float64], cfg: SafetyConfig) -> bool:
    """Position NED [m] within the geofence box (bounds included; NaN is outside)."""
    return all(lo <= p <= hi for p, lo, hi in zip(np.asarray(pos, float).tolist(),
                                                   cfg.fence_min, cfg.fence_max))


def clamp_to_fence(pos: NDArray[np.float64], cfg: SafetyConfig) -> NDArray[np.float64]:
    """``pos`` NED [m] pulled ``fence_margin`` inside the fence on every axis."""
    lo = np.asarray(cfg.fence_min) + cfg.fence_margin
    hi = np.asarray(cfg.fence_max) - cfg.fence_margin
    return np.clip(pos, np.minimum(lo, hi), np.maximum(lo, hi))


def stopping_point(pos: NDArray[np.float64], vel: NDArray[np.float64] | None,
                   cfg: SafetyConfig) -> NDArray[np.float64]:
    """Where the vehicle at ``pos`` [m NED] moving at ``vel`` [m/s NED] comes to rest when the
    braking starts now: per axis ``p + v t_lat + v |v| / (2 a)`` with ``t_lat`` =
    ``brake_latency`` and ``a`` = :attr:`SafetyConfig.brake_accel` (``vel`` None: ``pos``).
    A descent comes to rest on the ground at the latest: the stop is never below ``ground_z``
    (a landing's touchdown is not a fence breach)."""
    p = np.asarray(pos, float)
    if vel is None:
        return p.copy()
    v = np.asarray(vel, float)
    if not np.all(np.isfinite(v)):
        return p.copy()
    stop = p + v * cfg.brake_latency + v * np.abs(v) / (2.0 * cfg.brake_accel)
    stop[2] = min(stop[2], max(cfg.ground_z, p[2]))
    return stop


def hold_point(pos: NDArray[np.float64], vel: NDArray[np.float64] | None,
               cfg: SafetyConfig) -> tuple[float, float, float]:
    """The failsafe hold point: the stopping point inside the fence, never below the current
    altitude (a descent is never extended by a failsafe) [m NED]."""
    stop = stopping_point(pos, vel, cfg)
    stop[2] = min(stop[2], float(np.asarray(pos, float)[2]))
    return tuple(float(v) for v in clamp_to_fence(stop, cfg))  # type: ignore[return-value]


def _fmt(v: NDArray[np.float64]) -> str:
    return ", ".join(f"{x:.2f}" for x in np.asarray(v, float))


def _nominal_reason(inp: SafetyInputs, pos: NDArray[np.float64] | None,
                    cfg: SafetyConfig) -> str:
    """Why NOMINAL must end now ("" if it need not)."""
    if not inp.link_ok:
        return "link lost"
    if not inp.telemetry_age <= cfg.stale_s:
        return f"stale telemetry ({inp.telemetry_age * 1000:.0f} ms)"
    if inp.loop_slow:
        return "offboard loop too slow (scheduled late)"
    if not inp.command_ok:
        return "controller output not finite (held the last command for one period)"
    if pos is None:
        return ""
    if not inside_fence(pos, cfg):
        return "geofence breach at " + _fmt(pos)
    if inp.ref is not None and not inside_fence(inp.ref, cfg):
        return "geofence: the reference " + _fmt(inp.ref) + " is outside"
    stop = stopping_point(pos, inp.vel, cfg)
    if not inside_fence(stop, cfg):
        return "geofence: predicted stop at " + _fmt(stop)
    return ""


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
        reason = _nominal_reason(inp, pos, cfg)
        if reason:
            if pos is None:
                return state._to(Mode.STOPPED, now, reason + " before any position was known")
            if inp.on_ground:  # a hold point would spin the motors up: they stay off
                return state._to(Mode.STOPPED, now, reason + " on the ground")
            yaw = float(inp.yaw) if math.isfinite(inp.yaw) else 0.0
            return state._to(Mode.HOVER, now, reason, hold_pos=hold_point(pos, inp.vel, cfg),
                             hold_yaw=yaw)
        return state
    if not inp.link_ok and "link lost" not in state.reason:  # record it during a failsafe too
        state = replace(state, reason=f"{state.reason}; link lost",
                        events=state.events + ((now, state.mode.value, "link lost"),))
    if state.mode == Mode.HOVER:
        if now - state.since >= cfg.hover_s:
            return state._to(Mode.LAND, now, state.reason)
        return state
    # LAND: the hold point descends; stop when low enough or when the descent time is used up
    hold = _hold(state)
    alt0 = cfg.ground_z - hold[2]
    t_land = max(alt0, 0.0) / cfg.land_speed + 1.0
    fresh = pos is not None and inp.link_ok and inp.telemetry_age <= cfg.stale_s
    if (fresh and cfg.ground_z - pos[2] < cfg.stop_height) or now - state.since >= t_land:
        return state._to(Mode.STOPPED, now, state.reason)
    return state


def external_failsafe(state: SafetyState, now: float, reason: str,
                      pos: NDArray[np.float64] | None, yaw: float, on_ground: bool,
                      cfg: SafetyConfig) -> SafetyState:
    """A failsafe asked for from outside the loop (e.g. a swarm's separation monitor), from
    NOMINAL only (any other state is returned unchanged): HOVER at ``pos`` [m NED] pulled inside
    the fence, heading ``yaw`` [rad NED] (then LAND / STOPPED as every failsafe), or STOPPED
    when the vehicle is on the ground or its position is unknown. The hold point is the
    position itself, not the stopping point: a vehicle stopped because another is too close
    must not be sent further along its path towards it."""
    if state.mode != Mode.NOMINAL:
        return state
    if on_ground or pos is None:
        return state._to(Mode.STOPPED, now, reason + (" on the ground" if on_ground else
                                                      " before any position was known"))
    p = np.asarray(pos, float)
    if not np.all(np.isfinite(p)):
        return state._to(Mode.STOPPED, now, reason + " (no finite position)")
    hold = tuple(float(v) for v in clamp_to_fence(p, cfg))
    return state._to(Mode.HOVER, now, reason, hold_pos=hold,
                     hold_yaw=float(yaw) if math.isfinite(yaw) else 0.0)


def _hold(state: SafetyState) -> tuple[float, float, float]:
    if state.hold_pos is None:  # SafetyState refuses HOVER/LAND without one: a caller bug
        raise ConfigError(f"no failsafe hold point in mode {state.mode.value}")
    return state.hold_pos


def land_target(state: SafetyState, now: float, cfg: SafetyConfig) -> tuple[float, float, float]:
    """Hold point for HOVER / LAND at ``now`` (LAND: descending at ``land_speed``) [m NED]
    (ConfigError in a mode without one)."""
    x, y, z = _hold(state)
    if state.mode == Mode.LAND:
        z = min(cfg.ground_z, z + cfg.land_speed * max(0.0, now - state.since))
    return (x, y, z)


def limit_command(roll: float, pitch: float, thrust: float,
                  cfg: SafetyConfig) -> tuple[float, float, float] | None:
    """Clamp a commanded attitude [rad] and collective thrust [N]; the tilt (angle between body z
    and vertical) is limited to ``tilt_max`` keeping the roll/pitch ratio. A non-finite input
    has no safe clamped value: None (the caller holds its last valid command for one period,
    then the failsafe's onboard position hold takes over, see ``FlightController``)."""
    if not (math.isfinite(roll) and math.isfinite(pitch) and math.isfinite(thrust)):
        return None
    tilt = math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))
    if tilt > cfg.tilt_max:
        s = cfg.tilt_max / tilt
        roll, pitch = roll * s, pitch * s
    return roll, pitch, min(max(thrust, cfg.thrust_min), cfg.thrust_max)


def offboard_heading_error(yaw: float | None) -> str:
    """Why heading ``yaw`` [rad NED] cannot be flown in offboard mode ("" if it can).

    Offboard attitude setpoints (RPYT) carry only a yaw *rate*, and the firmware INDI's rate
    mode collapses its yaw reference to ~0 every 2 ms (firmware-indi.md 1.2): an offboard
    flight holds heading 0 whatever it sends, so any other heading is refused, not ignored."""
    if yaw is None or abs(float(yaw)) <= 1e-6:
        return ""
    return (f"heading {math.degrees(float(yaw)):.1f} deg needs onboard mode: the firmware INDI "
            "discards the yaw of attitude setpoints (offboard flies heading 0)")
