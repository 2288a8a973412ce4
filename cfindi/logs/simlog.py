"""A simulation result (cfindi.sim.SimResult) as a cfindi flight log with firmware names.

Columns are what the real Crazyflie would log, converted by cfindi.frames from the simulator's
*measured* signals (with the sensor noise of the run): ``gyro.*`` [deg/s FLU], ``acc.*`` [g FLU],
``stateEstimate.*`` (ENU, degrees, legacy pitch), ``motor.m1..m4`` (PWM controllers), every
controller signal whose name is a firmware log name (``ctrlINDI.*``, ``posCtrlIndi.*``,
``controller.*``) as is, other controller signals as ``sim.ctrl.<name>``, and ground truth in the
mock's ``sim.*`` names (``sim.w1..w4`` rotor speeds [rad/s], ``sim.addMass`` [kg]). Mass changes
of the disturbance become ``mass_attach``/``mass_detach`` events.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from cfindi import frames
from cfindi.logs.meta import LogBlock, LogMeta
from cfindi.logs.writer import write_log

_FW_PREFIXES = ("ctrlINDI.", "posCtrlIndi.", "controller.", "stabilizer.", "motor.", "pm.")


def _fw_log_names() -> set[str]:
    names: set[str] = set()
    try:
        from cfindi.fw import names as fwn

        names |= set(fwn.LOG_BY_NAME)
    except Exception:  # noqa: BLE001
        pass
    try:
        from cfindi.fw import toc

        names |= {v.name for v in toc.LOG_VARS}
    except Exception:  # noqa: BLE001
        pass
    return names


def sim_columns(result: Any) -> dict[str, np.ndarray]:
    """Firmware-named columns of a single-vehicle SimResult (see module docstring)."""
    from cfindi.control import base

    m = np.asarray(result.meas)
    cols: dict[str, np.ndarray] = {}
    g = frames.frd_to_gyro_fw(m[:, base.M_GYRO])
    a = frames.frd_to_acc_fw(m[:, base.M_ACC])
    for k, ax in enumerate("xyz"):
        cols[f"gyro.{ax}"] = g[:, k]
    for k, ax in enumerate("xyz"):
        cols[f"acc.{ax}"] = a[:, k]
    pos = frames.ned_to_enu(m[:, base.M_POS])
    vel = frames.ned_to_enu(m[:, base.M_VEL])
    for k, ax in enumerate("xyz"):
        cols[f"stateEstimate.{ax}"] = pos[:, k]
    for k, ax in enumerate("xyz"):
        cols[f"stateEstimate.v{ax}"] = vel[:, k]
    from cfindi.dynamics.rotations import quat_to_euler

    r, p, y = frames.ned_to_fw_attitude(quat_to_euler(m[:, base.M_QUAT]))
    cols["stateEstimate.roll"], cols["stateEstimate.pitch"], cols["stateEstimate.yaw"] = r, p, y
    if str(result.info.get("u_unit", "")).lower().startswith("pwm"):
        for j in range(4):
            cols[f"motor.m{j + 1}"] = np.asarray(result.u)[:, j]
    fw = _fw_log_names()
    for name, v in result.ctrl.items():
        v = np.asarray(v, dtype=float)
        if v.ndim != 1:
            continue
        if name in fw or name.startswith(_FW_PREFIXES):
            cols[name] = v
        else:
            cols[f"sim.ctrl.{name}"] = v
    x = np.asarray(result.x)
    for j in range(4):
        cols[f"sim.w{j + 1}"] = x[:, 13 + j]
    cols["sim.addMass"] = np.asarray(result.dist)[:, 6] if np.ndim(result.dist) == 2 else \
        np.full(len(result.t), float(np.asarray(result.dist).reshape(-1, 10)[0, 6]))
    return cols


def mass_events(t: np.ndarray, mass: np.ndarray) -> list[dict[str, Any]]:
    """``mass_attach``/``mass_detach`` events where the extra mass [kg] changes."""
    ev = []
    for k in np.flatnonzero(np.diff(mass) != 0.0) + 1:
        dm = float(mass[k] - mass[k - 1])
        ev.append({"t": float(t[k]), "kind": "mass_attach" if dm > 0 else "mass_detach",
                   "mass_kg": abs(dm), "total_extra_kg": float(mass[k])})
    return ev


def write_sim_log(result: Any, path: str | Path, *, vehicle: Any = None, controller: Any = None,
                  params: Mapping[str, float] | None = None, truth: Mapping[str, Any] | None = None,
                  events: list[dict[str, Any]] | None = None,
                  extra: Mapping[str, Any] | None = None) -> Path:
    """Write a single-vehicle SimResult as a cfindi log (CSV + sidecar) and return the CSV path.

    ``vehicle`` (VehicleParams) and ``controller`` are recorded in the sidecar; ``params`` are
    the firmware parameter values in force; ``truth`` the true values estimators should find.
    """
    cols = sim_columns(result)
    t = np.asarray(result.t, dtype=float)
    veh: dict[str, Any] = {}
    if vehicle is not None:
        veh = dataclasses.asdict(vehicle) if dataclasses.is_dataclass(vehicle) else dict(vehicle)
        veh.pop("sources", None)
    ctrl = {}
    if controller is not None:
        ctrl = {"name": getattr(controller, "name", type(controller).__name__),
                "class": type(controller).__name__,
                "rate_hz": float(getattr(controller, "rate_hz", float("nan"))),
                "output": getattr(controller, "output", "")}
    rate = float(1.0 / np.median(np.diff(t))) if t.size > 1 else None
    ev = mass_events(t, cols["sim.addMass"]) + list(events or [])
    meta = LogMeta(source="sim", vehicle=veh, controller=ctrl, params=dict(params or {}),
                   blocks=[LogBlock("sim", 1000.0 / rate if rate else 0.0, tuple(cols))],
                   rate_hz=rate, firmware="cfindi simulator", events=ev,
                   truth=dict(truth or {}), extra=dict(extra or {}))
    meta.units.update({"sim.addMass": "kg", **{f"sim.w{j}": "rad/s" for j in range(1, 5)}})
    return write_log(path, t, cols, meta)
