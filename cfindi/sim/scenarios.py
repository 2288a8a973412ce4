"""Scenarios of ``cfindi sim``: reference/disturbance schedules, controller factory, runners.

* ``hover``: hold (0, 0, -1) m for the duration (default 10 s).
* ``steps``: the thesis' x-position step sequence (Figs 3-2/3-3): +1 m at 1 s, -0.5 m at 7 s,
  +0.5 m at 13 s, 0 at 19 s (25 s).
* ``gyro``: ``steps`` with and without the rotor gyroscopic/spin-up moments in the plant (Fig 3-4).
* ``disturbance``: hover, 5 g attached at the CG at 2 s and removed at 6 s (Fig 4-2), 10 s.
* ``montecarlo``: N vehicles in one batch, mass, inertia and thrust coefficient drawn uniformly
  within +-20 % (seeded), independent sensor noise, 1 m x step at 1 s (8 s); the controller keeps
  the nominal model.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from cfindi.control.base import MODE_POSITION, N_REF, R_MODE
from cfindi.dynamics.disturbances import Disturbance, Step
from cfindi.dynamics.sensors import SensorConfig
from cfindi.dynamics.state import hover_state
from cfindi.errors import ConfigError
from cfindi.params.vehicle import VehicleParams
from cfindi.sim.result import SimResult
from cfindi.sim.simulate import simulate

HOVER_POS = (0.0, 0.0, -1.0)
#: thesis-like x step sequence: (time [s], x reference [m])
STEP_SEQUENCE: tuple[tuple[float, float], ...] = ((1.0, 1.0), (7.0, -0.5), (13.0, 0.5), (19.0, 0.0))
DIST_MASS_KG = 0.005
DIST_T_ON, DIST_T_OFF = 2.0, 6.0
SCENARIOS = ("hover", "steps", "gyro", "disturbance", "montecarlo")
DEFAULT_DURATION = {"hover": 10.0, "steps": 25.0, "gyro": 25.0, "disturbance": 10.0,
                    "montecarlo": 8.0}


def step_reference(steps: tuple[tuple[float, float], ...], base=HOVER_POS, axis: int = 0
                   ) -> Callable[[np.ndarray], np.ndarray]:
    """Piecewise-constant position reference: ``axis`` jumps to each value at its time."""
    def ref(t: np.ndarray) -> np.ndarray:
        r = np.zeros((len(t), N_REF))
        r[:, 0:3] = base
        for t_s, v in steps:
            r[t >= t_s, axis] = v
        r[:, R_MODE] = MODE_POSITION
        return r
    return ref


def make_controller(kind: str, vehicle: VehicleParams, outer_rate_hz: float | None = None,
                    gains: str | None = None):
    """Controller for ``vehicle`` (its nominal model): ``thesis`` (ThesisINDI) or ``firmware``."""
    if kind == "thesis":
        from cfindi.control.gains import load_gains
        from cfindi.control.thesis import ThesisINDI

        g = load_gains(gains or "thesis")
        if outer_rate_hz is not None:
            g = g.with_(outer_rate_hz=float(outer_rate_hz))
        return ThesisINDI(vehicle, g)
    if kind == "firmware":
        try:
            from cfindi.fw import indi as fw_indi
        except ModuleNotFoundError as exc:
            raise ConfigError("firmware-form INDI (cfindi/fw/indi.py) is not available yet") from exc
        if vehicle.motor_map is None:
            raise ConfigError(f"the firmware controller needs a vehicle with a motor_map (cf21), "
                              f"not {vehicle.name!r}")
        if outer_rate_hz not in (None, 500.0):
            raise ConfigError("the firmware INDI runs both loops at 500 Hz (no outer-rate option)")
        return fw_indi.FirmwareINDI()
    raise ConfigError(f"unknown controller {kind!r} (thesis | firmware)")


@dataclass
class ScenarioRun:
    """Results of one scenario: the main result, optional extra runs, scenario facts."""

    name: str
    result: SimResult
    extra: dict[str, SimResult] = field(default_factory=dict)
    facts: dict[str, Any] = field(default_factory=dict)


def _perturbed(vehicle: VehicleParams, n: int, spread: float, rng: np.random.Generator
               ) -> tuple[list[VehicleParams], dict[str, np.ndarray]]:
    f = rng.uniform(1 - spread, 1 + spread, size=(n, 3))
    out = []
    inertia = vehicle.inertia_matrix
    for i in range(n):
        I = inertia * f[i, 1]
        out.append(vehicle.with_(
            name=f"{vehicle.name}#mc{i}", mass=vehicle.mass * f[i, 0],
            inertia=tuple(tuple(float(v) for v in row) for row in I),
            thrust_lin=vehicle.thrust_lin * f[i, 2], thrust_quad=vehicle.thrust_quad * f[i, 2],
            torque_lin=vehicle.torque_lin * f[i, 2], torque_quad=vehicle.torque_quad * f[i, 2]))
    return out, {"mass_factor": f[:, 0], "inertia_factor": f[:, 1], "thrust_factor": f[:, 2]}


def run_scenario(name: str, vehicle: VehicleParams, controller_kind: str = "thesis", *,
                 duration: float | None = None, outer_rate_hz: float | None = None,
                 sensors: SensorConfig | None = None, seed: int = 0, n: int = 100,
                 spread: float = 0.2, plant_rate_hz: float = 1000.0,
                 wind: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> ScenarioRun:
    """Run scenario ``name`` (see module docstring) and return its results.

    ``wind``: constant wind velocity, world NED [m/s], added to every scenario's disturbance.
    """
    if name not in SCENARIOS:
        raise ConfigError(f"unknown scenario {name!r}; choose from {SCENARIOS}")
    duration = DEFAULT_DURATION[name] if duration is None else float(duration)
    sensors = SensorConfig.crazyflie() if sensors is None else sensors
    if controller_kind == "firmware":
        sensors = SensorConfig(**{**sensors.__dict__, "rotor_measured": False})
    ctrl = make_controller(controller_kind, vehicle, outer_rate_hz)
    x0 = hover_state(vehicle, HOVER_POS)
    wind = tuple(float(w) for w in wind)
    if len(wind) != 3 or not all(np.isfinite(wind)):
        raise ConfigError(f"wind must be 3 finite numbers (m/s, NED), got {wind}")
    common = dict(duration=duration, x0=x0, sensors=sensors, seed=seed, plant_rate_hz=plant_rate_hz,
                  disturbance=Disturbance(wind=wind))
    facts: dict[str, Any] = {"scenario": name, "vehicle": vehicle.name,
                             "controller": controller_kind, "duration_s": duration, "seed": seed,
                             "wind_ned_mps": list(wind)}
    if name == "hover":
        res = simulate(ctrl, vehicle, reference=step_reference((), HOVER_POS), **common)
        return ScenarioRun(name, res, facts=facts)
    if name in ("steps", "gyro"):
        ref = step_reference(STEP_SEQUENCE)
        res = simulate(ctrl, vehicle, reference=ref, **common)
        facts["steps"] = [list(s) for s in STEP_SEQUENCE]
        if name == "steps":
            return ScenarioRun(name, res, facts=facts)
        ctrl2 = make_controller(controller_kind, vehicle, outer_rate_hz)
        res_off = simulate(ctrl2, vehicle.with_(rotor_gyro=False), reference=ref, **common)
        dx = np.abs(res.pos - res_off.pos)
        facts["max_position_difference_m"] = float(np.max(dx))
        facts["max_pitch_difference_deg"] = float(np.degrees(np.max(np.abs(res.euler[:, 1] - res_off.euler[:, 1]))))
        return ScenarioRun(name, res, extra={"no_gyro": res_off}, facts=facts)
    if name == "disturbance":
        dist = Disturbance(mass=(Step(DIST_T_ON, DIST_T_OFF, DIST_MASS_KG),), wind=wind)
        res = simulate(ctrl, vehicle, reference=step_reference((), HOVER_POS),
                       **{**common, "disturbance": dist})
        facts.update(mass_kg=DIST_MASS_KG, t_attach_s=DIST_T_ON, t_remove_s=DIST_T_OFF,
                     disturbance_acc_mps2=DIST_MASS_KG * vehicle.gravity / vehicle.mass)
        return ScenarioRun(name, res, facts=facts)
    # montecarlo
    rng = np.random.default_rng(seed)
    plist, factors = _perturbed(vehicle, n, spread, rng)
    x0b = np.stack([hover_state(p, HOVER_POS) for p in plist])
    res = simulate(ctrl, plist, reference=step_reference(((1.0, 1.0),)),
                   **{**common, "x0": x0b}, batch=n, log_every=5, record_ctrl=False)
    facts.update(n=n, spread=spread, **{k: v.tolist() for k, v in factors.items()})
    return ScenarioRun(name, res, facts=facts)
