"""Execution of each mission step type on a :class:`~cfindi.mission.runner.Flight`.

Every function drives the reference (or the vehicle), waits for the step's duration on the
flight's cancel event (returns early when cancelled or when a failsafe takes over), and returns the
evaluation windows ``(t0, t1, target NED, label)`` for the step's criteria. Times are host
monotonic seconds.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cfindi import frames
from cfindi.errors import MissionAbort
from cfindi.fw import link_names as N
from cfindi.offboard.landing import IDLE_S, begin_landing

if TYPE_CHECKING:
    from cfindi.mission.flight import Flight
    from cfindi.mission.spec import Step


@dataclass(frozen=True)
class Window:
    t0: float
    t1: float
    target: tuple[float, float, float]
    label: str = ""


def _pos(f: Flight) -> np.ndarray:
    st = f.ctrl.state
    if st is None:
        raise MissionAbort("no telemetry from the vehicle")
    return st.pos.copy()


def _tup(p: np.ndarray) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))


def _say_if_slowed(f: Flight, step: Step, actual: float, asked: float) -> None:
    """Tell the operator when the reference ramp was stretched to the safety ``speed_max``."""
    if actual > asked + 1e-9:
        f.say(f"step {step.index + 1} ({step.type}): ramp slowed to {actual:.2f} s "
              f"(asked {asked:g} s): the reference moves at most speed_max = "
              f"{f.reference.speed_max:g} m/s")


def step_arm(f: Flight, step: Step) -> list[Window]:
    f.vehicle.arm()
    f.say("armed (supervisor)")
    return []


def step_takeoff(f: Flight, step: Step) -> list[Window]:
    p0 = _pos(f)
    f.ground_z = float(p0[2])
    target = (float(p0[0]), float(p0[1]), f.ground_z - step.height)
    now = f.clock()
    f.reference.hold(_tup(p0), now=now)
    f.ctrl.ground_idle = False
    dur = f.reference.ramp_to(target, step.duration, now)
    _say_if_slowed(f, step, dur, step.duration)
    f.airborne = True
    f.wait(max(step.duration, dur) + step.hold)
    return [Window(now, f.clock(), target, f"takeoff to {step.height:g} m")]


def step_hover(f: Flight, step: Step) -> list[Window]:
    target = _tup(f.reference.target())
    now = f.clock()
    f.reference.hold(target, now=now)
    f.wait(step.duration)
    return [Window(now, f.clock(), target, "hover")]


def step_goto(f: Flight, step: Step) -> list[Window]:
    now = f.clock()
    dur = f.reference.ramp_to(step.pos_ned, step.ramp, now, yaw=step.yaw)
    _say_if_slowed(f, step, dur, step.ramp)
    f.wait(max(step.duration, dur))
    return [Window(now, f.clock(), step.pos_ned, f"go to {list(step.pos_ned)}")]


def step_steps(f: Flight, step: Step) -> list[Window]:
    wins = []
    for k, target in enumerate(step.targets):
        now = f.clock()
        f.reference.step_to(target, now, yaw=step.yaw)
        f.say(f"  step {k + 1}/{len(step.targets)} -> {list(target)}")
        f.wait(step.hold)
        wins.append(Window(now, f.clock(), target, f"step {k + 1} to {list(target)}"))
        if f.stopping:
            break
    return wins


def step_excite(f: Flight, step: Step) -> list[Window]:
    target = _tup(f.reference.target())
    now = f.clock()
    f.reference.excite("xyz".index(step.axis), step.kind, step.amplitude, step.duration, now,
                       step.f0, step.f1)
    f.recorder.event(now, "excitation", axis=step.axis, signal=step.kind,
                     amplitude=step.amplitude)
    f.wait(step.duration)
    return [Window(now, f.clock(), target, f"{step.kind} on {step.axis}")]


def step_thrust_steps(f: Flight, step: Step) -> list[Window]:
    """Open-loop thrust levels hover·(1+a, 1−a, 1, 1−a, 1+a, 1) held ``hold`` s each, level
    attitude (no net vertical speed per period): clean steps for the actuator estimator
    (eq 3.11) and excitation for the thrust map (eq 3.17). The hover command is the median
    ``ctrlINDI.cmd_thrust`` over ``settle`` s of closed-loop hover first. The levels stop early
    (closed loop again) if the vehicle leaves 0.3 m around where they started."""
    from cfindi.fw.ident_names import CMD_THRUST_INDI
    from cfindi.link.setpoints import AttitudeSetpoint

    extra = f.recorder.extra
    if extra is None or CMD_THRUST_INDI not in extra.names:
        raise MissionAbort(f"thrust_steps: {CMD_THRUST_INDI} is not logged")
    target = _tup(f.reference.target())
    now = f.clock()
    f.reference.hold(target, now=now)
    seen: list[float] = []

    def collect(s) -> None:
        seen.append(float(s.values[CMD_THRUST_INDI]))

    extra.on_sample.connect(collect)
    try:
        f.wait(step.settle)
    finally:
        extra.on_sample.disconnect(collect)
    if f.stopping:
        return []
    hover = float(np.median(seen)) if seen else float("nan")
    if not 5000.0 <= hover <= 55000.0:
        raise MissionAbort(f"thrust_steps: implausible hover command {hover:.0f} "
                           f"({len(seen)} samples)")
    a = step.amplitude
    levels = [1 + a, 1 - a, 1.0, 1 - a, 1 + a, 1.0] * int(step.repeat)
    p0 = _pos(f)
    t0 = f.clock()
    stop = [False]

    def override(t: float, st) -> AttitudeSetpoint | None:
        k = int((t - t0) / step.hold)
        if stop[0] or k >= len(levels) or st is None or \
                float(np.linalg.norm(st.pos - p0)) > 0.3:
            stop[0] = True
            return None
        return AttitudeSetpoint(0.0, 0.0, 0.0, int(min(60000.0, hover * levels[k])))

    f.recorder.event(t0, "thrust_steps", hover_cmd=hover, amplitude=a, hold=step.hold,
                     levels=len(levels))
    f.say(f"  thrust steps around {hover:.0f}: ±{a:.0%}, {len(levels)} x {step.hold:g} s")
    # the firmware locks RPYT thrust until one zero-thrust RPYT after position setpoints
    # (crtp_commander_rpyt.c): the streamer sends it right before the first level. Armed
    # BEFORE the override: a level pushed first would go out locked (thrust 0, a fall)
    f.vehicle.streamer.send(AttitudeSetpoint(0.0, 0.0, 0.0, int(hover * levels[0])), unlock=True)
    f.ctrl.open_loop = override
    try:
        f.wait(len(levels) * step.hold)
    finally:
        f.ctrl.open_loop = None
        f.reference.hold(target, now=f.clock())
    if stop[0] and f.clock() - t0 < len(levels) * step.hold - 0.05:
        f.say("  thrust steps stopped early: the vehicle left 0.3 m around the start")
        f.recorder.event(f.clock(), "thrust_steps_stopped", after_s=f.clock() - t0)
    return [Window(now, f.clock(), target, "thrust steps")]


def _set_sim(f: Flight, name: str, value: float) -> None:
    f.vehicle.params.set(name, float(value))


def step_disturb(f: Flight, step: Step) -> list[Window]:
    target = _tup(f.reference.target())
    now = f.clock()
    if step.action == "attach_mass":
        _set_sim(f, N.SIM_ADD_MASS, step.mass)
        f.recorder.event(now, "mass_attach", mass_kg=step.mass)
    elif step.action == "remove_mass":
        _set_sim(f, N.SIM_ADD_MASS, 0.0)
        f.recorder.event(now, "mass_remove")
    else:
        wind = np.zeros(3) if step.action == "calm" else np.asarray(step.wind_ned, float)
        for name, v in zip(N.SIM_WIND, frames.ned_to_enu(wind)):
            _set_sim(f, name, float(v))
        f.recorder.event(now, "wind", wind_ned=[float(w) for w in wind])
    f.say(f"  disturbance: {step.action}")
    f.wait(step.duration)
    return [Window(now, f.clock(), target, step.action)]


def step_wait(f: Flight, step: Step) -> list[Window]:
    f.wait(step.duration)
    return []


def step_land(f: Flight, step: Step | None, duration: float = 2.0) -> list[Window]:
    """Ramp the reference to the ground, then motors off and release the setpoint stream
    (:mod:`cfindi.offboard.landing`; a failsafe taking over ends the wait)."""
    dur = duration if step is None else step.duration
    now = f.clock()

    def pos() -> np.ndarray | None:
        st = f.ctrl.state
        return None if st is None else st.pos

    landing = begin_landing(f.reference, f.ground_z, dur, now, pos, f.ctrl)
    while landing(f.clock()) is None:
        if f.failsafe_active:
            landing.motors_off(f.clock())  # as before: the failsafe's setpoints win anyway
            f.wait(IDLE_S, honour_cancel=False)
            break
        f.wait(0.05, honour_cancel=False)
    f.airborne = False
    return [Window(now, f.clock(), landing.ground, "land")]


RUNNERS = {"arm": step_arm, "takeoff": step_takeoff, "hover": step_hover, "goto": step_goto,
           "steps": step_steps, "excite": step_excite, "disturb": step_disturb,
           "thrust_steps": step_thrust_steps, "wait": step_wait, "land": step_land}
