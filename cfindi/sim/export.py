"""Write a simulated flight in the project flight-log format (cfindi.logs: CSV + JSON sidecar).

Columns carry the firmware's variable names (from cfindi.fw.link_names) in the firmware's units
and frames (converted with cfindi.frames), so estimators read simulated and real flights alike:
gyro.* [deg/s FLU], acc.* [g FLU], stateEstimate.* [m, m/s ENU; deg legacy pitch; quaternion
FLU->ENU], motor.m1..m4 [PWM ratio], pm.vbat [V]. Firmware-named controller signals (names with
a dot) are added as they are; ``sim.*`` columns hold the true plant values (SI, NED/FRD).
The sidecar ``truth`` holds the plant parameters.
"""
from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np

from cfindi import frames
from cfindi.dynamics import actuators
from cfindi.dynamics.rotations import quat_to_euler
from cfindi.fw import link_names as N
from cfindi.logs import LogMeta, write_log
from cfindi.params.vehicle import VehicleParams
from cfindi.sim.result import SimResult


def flight_log_columns(res: SimResult, vehicle: VehicleParams) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Columns (firmware names -> arrays) and units of a single-vehicle result."""
    m = res.meas
    cols: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}

    def put(names, arr, unit):
        for k, nme in enumerate(names):
            cols[nme] = arr[:, k]
            units[nme] = unit

    put(N.GYRO, frames.frd_to_gyro_fw(m[:, 10:13]), "deg/s")
    put(N.ACC_BODY, frames.frd_to_acc_fw(m[:, 13:16], vehicle.gravity), "g")
    put(N.POS, frames.ned_to_enu(m[:, 0:3]), "m")
    put(N.VEL, frames.ned_to_enu(m[:, 3:6]), "m/s")
    q_enu = frames.quat_ned_to_enu(m[:, 6:10])
    put(N.QUAT, q_enu, "")
    r, p, y = frames.ned_to_fw_attitude(quat_to_euler(m[:, 6:10]))
    put(N.RPY, np.column_stack([r, p, y]), "deg")
    vbat = float(res.info.get("vbat", np.nan))
    if res.info.get("u_unit", "").startswith("PWM"):
        pwm = res.u
    elif vehicle.motor_map is not None:
        pwm = actuators.rotor_speed_to_pwm(res.rotor_cmd, vehicle, vbat)
    else:
        pwm = None
    if pwm is not None:
        put(N.MOTOR, np.clip(np.round(pwm), 0, 65535), "")
    if np.isfinite(vbat):
        cols[N.VBAT] = np.full(res.t.shape, vbat)
        units[N.VBAT] = "V"
    for name, v in res.ctrl.items():
        if "." in name:
            cols[name] = np.asarray(v, float)
        elif np.ndim(v) == 1:   # thesis-form internals (e.g. acc_ref_z) for cfindi.analysis
            cols[f"sim.ctrl.{name}"] = np.asarray(v, float)
    for k, ax in enumerate(("x_n", "y_e", "z_d")):
        cols[f"sim.{ax}"] = res.pos[:, k]
        units[f"sim.{ax}"] = "m NED (true)"
    for k, ax in enumerate("pqr"):
        cols[f"sim.{ax}"] = res.rates[:, k]
        units[f"sim.{ax}"] = "rad/s FRD (true)"
    for j in range(4):
        cols[f"sim.omega_m{j + 1}"] = res.rotor[:, j]
        units[f"sim.omega_m{j + 1}"] = "rad/s (true rotor speed)"
        cols[f"sim.omega_cmd_m{j + 1}"] = res.rotor_cmd[:, j]
        units[f"sim.omega_cmd_m{j + 1}"] = "rad/s (plant input)"
    cols["sim.extra_mass"] = res.dist[:, 6]
    units["sim.extra_mass"] = "kg"
    return cols, units


def write_flight_log(res: SimResult, vehicle: VehicleParams, path: str | Path,
                     scenario: str = "") -> Path:
    """Write ``res`` (single vehicle) as a cfindi flight log at ``path`` (+ sidecar)."""
    cols, units = flight_log_columns(res, vehicle)
    truth = {k: v for k, v in asdict(vehicle).items() if k != "sources"}
    events = []
    mass = res.dist[:, 6]
    for i in np.flatnonzero(np.diff(mass) != 0) + 1:
        kind = "mass_attach" if mass[i] > mass[i - 1] else "mass_remove"
        events.append({"t": float(res.t[i]), "kind": kind, "mass_kg": float(abs(mass[i] - mass[i - 1]))})
    meta = LogMeta(source="sim", vehicle={"name": vehicle.name},
                   controller={"name": res.info.get("controller")},
                   rate_hz=res.info.get("controller_rate_hz", 500.0) / max(1, res.info.get("log_every", 1)),
                   units=units, events=events, truth={"vehicle": truth},
                   extra={"scenario": scenario, "sim_info": {k: v for k, v in res.info.items()
                                                             if k != "sensors"}})
    return write_log(path, res.t, cols, meta)
