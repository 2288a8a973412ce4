"""Fly an identification manoeuvre in the simulator and write the flight log (cfindi format).

Uses the project's simulator (cfindi.sim.simulate) with the firmware-form INDI
(cfindi.fw.indi.FirmwareINDI) in attitude mode, the simulator's sensor noise, and the
simulator's log export (cfindi.sim.export), so the estimators see what a real flight log holds.
The true plant values go to the sidecar ``truth`` (see :func:`truth_values`).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from cfindi.control.base import M_POS, M_VBAT, M_VEL, N_MEAS, R_THRUST
from cfindi.fw import ident_names as FN
from cfindi.ident.manoeuvres import Manoeuvre, identification_manoeuvre
from cfindi.params.vehicle import VehicleParams


class IdentificationPilot:
    """Wraps the onboard controller for an attitude-mode identification flight.

    * Altitude assist: the reference thrust gets a slow PD correction on the (0.1 s low-passed)
      measured altitude and vertical speed, m·(k_p·Δz + k_d·v_z) (like a ground-station
      althold), so the attitude-mode flight does not drift into the floor. During
      ``thrust_steps`` the correction is only updated at the step boundaries (every ``hold``),
      so the command stays piecewise constant and the steps stay clean (eq 3.11).
    * Warm battery filter: the firmware starts its battery-voltage filter at 4.2 V at boot; on a
      real vehicle it has converged long before take-off, so it starts at the measured voltage.
    """

    def __init__(self, inner: Any, manoeuvre: Manoeuvre, mass: float, *, kp: float = 2.0,
                 kd: float = 2.5) -> None:
        self.inner, self.man, self.mass, self.kp, self.kd = inner, manoeuvre, mass, kp, kd
        self.name, self.output, self.rate_hz = inner.name, inner.output, inner.rate_hz
        self.n_state = inner.n_state
        self._k = 0
        self._corr = 0.0
        self._zf = self._vf = None

    def init(self, batch_shape: tuple[int, ...] = (), meas: np.ndarray | None = None):
        self._k, self._corr, self._zf, self._vf = 0, 0.0, None, None
        vbat = float(np.asarray(meas)[..., M_VBAT].reshape(-1)[0]) if meas is not None else 4.2
        kw = {"vbat": vbat} if math.isfinite(vbat) and "vbat" in \
            self.inner.init.__code__.co_varnames else {}
        return self.inner.init(batch_shape, meas=meas, **kw)

    def _segment(self, t: float) -> tuple[str, float, float]:
        for seg, t0 in zip(self.man.segments, self.man.starts):
            if t0 <= t < t0 + seg.duration:
                return seg.kind, t0, seg.hold
        return "hover", 0.0, 0.0

    def step_inplace(self, state, meas, ref, u_out) -> None:
        t = self._k / self.rate_hz
        self._k += 1
        m = np.asarray(meas).reshape(-1, N_MEAS)[0]
        z, vz = float(m[M_POS.start + 2]), float(m[M_VEL.start + 2])
        a = 1.0 / (0.1 * self.rate_hz)        # 0.1 s first-order low-pass of the estimates
        self._zf = z if self._zf is None else self._zf + a * (z - self._zf)
        self._vf = vz if self._vf is None else self._vf + a * (vz - self._vf)
        kind, t0, hold = self._segment(t)
        n_hold = int(round(hold * self.rate_hz)) if kind == "thrust_steps" else 1
        k_in = int(round((t - t0) * self.rate_hz))
        if kind != "thrust_steps" or k_in % max(n_hold, 1) == 0:
            dz = self._zf - self.man.position[2]
            corr = self.mass * (self.kp * dz + self.kd * self._vf)
            self._corr = float(np.clip(corr, -0.25 * self.man.hover_thrust,
                                       0.25 * self.man.hover_thrust))
        r = np.array(ref, dtype=float, copy=True)
        r[..., R_THRUST] += self._corr
        self.inner.step_inplace(state, meas, r, u_out)

    def log(self, state):
        return self.inner.log(state)


def truth_values(vehicle: VehicleParams) -> dict[str, float]:
    """True firmware-unit values of the plant, from its physics at hover (cf21-type vehicles).

    g1_* [rad/s² per legacy mixer unit] = (I⁻¹)_ii · moment per unit: roll/pitch each motor
    moves by ±u/2 (lever ``lever_y``/``lever_x``), yaw ±u per motor with drag torque
    ``torque_quad/thrust_quad``·T; per-motor thrust per unit k = THRUST_MAX/65535.
    G2 [rad/s² per unit/s] = (I⁻¹)_zz · 4·I_r·dΩ/dcmd (spin-up reaction); firmware g2 = G2·500.
    K_cmd = 4k/m; τ = motor_tau. Checked against the plant's finite differences in the tests.
    """
    mm = vehicle.motor_map
    if mm is None:
        raise ValueError("truth values need a vehicle with a motor_map (firmware command chain)")
    from cfindi.dynamics.actuators import CMD_MAX

    k = mm.cmd_thrust_max / CMD_MAX
    Iinv = np.linalg.inv(vehicle.inertia_matrix)
    t_hover = vehicle.mass * vehicle.gravity / 4.0
    w0 = vehicle.hover_rotor_speed()
    dT_dw = vehicle.thrust_lin + 2.0 * vehicle.thrust_quad * w0
    dQ_dw = vehicle.torque_lin + 2.0 * vehicle.torque_quad * w0
    dw_dcmd = k / dT_dw
    g1_p = Iinv[0, 0] * 2.0 * vehicle.lever_y * k
    g1_q = Iinv[1, 1] * 2.0 * vehicle.lever_x * k
    g1_r = Iinv[2, 2] * 4.0 * dQ_dw * dw_dcmd
    g2_si = Iinv[2, 2] * 4.0 * vehicle.rotor_inertia * dw_dcmd if vehicle.rotor_gyro else 0.0
    return {FN.G1[0]: float(g1_p), FN.G1[1]: float(g1_q),
            FN.G1[2]: float(g1_r), "G2_si": float(g2_si), FN.G2: float(g2_si * 500),
            "tau": float(vehicle.motor_tau), "K_cmd": float(4.0 * k / vehicle.mass),
            "hover_thrust_N_per_motor": float(t_hover)}


def simulate_identification(vehicle: VehicleParams, path: str | Path, *,
                            manoeuvre: Manoeuvre | None = None, sensors: Any = None,
                            seed: int = 0, duration: float | None = None,
                            controller: str = "indi",
                            params: dict[str, float] | None = None) -> tuple[Any, Path]:
    """Fly ``manoeuvre`` (default :func:`identification_manoeuvre`) with the firmware INDI
    (``controller="indi"``) or the firmware PID (``"pid"``, as the thesis' first estimates were
    made) on ``vehicle``; write the log to ``path``. ``params`` are firmware parameter values
    set on the onboard controller before take-off (as an upload would), e.g. identified ones.
    Returns (SimResult, log path)."""
    from cfindi.dynamics.sensors import SensorConfig
    from cfindi.dynamics.state import hover_state
    from cfindi.fw.indi import FirmwareINDI
    from cfindi.logs.meta import read_sidecar, sidecar_path, write_sidecar
    from cfindi.sim.export import write_flight_log
    from cfindi.sim.simulate import simulate

    man = manoeuvre or identification_manoeuvre(vehicle.mass * vehicle.gravity,
                                                max_thrust=vehicle.max_thrust())
    sensors = SensorConfig.crazyflie() if sensors is None else sensors
    if hasattr(sensors, "rotor_measured"):
        import dataclasses

        sensors = dataclasses.replace(sensors, rotor_measured=False)
    if controller == "indi":
        onboard = FirmwareINDI()
    elif controller == "pid":
        from cfindi.fw.pid_controller import FirmwarePID

        onboard = FirmwarePID()
    else:
        from cfindi.errors import ConfigError

        raise ConfigError(f"unknown onboard controller {controller!r} (indi | pid)")
    for name, value in (params or {}).items():
        onboard.params.set(name, value)
    ctrl = IdentificationPilot(onboard, man, vehicle.mass)
    res = simulate(ctrl, vehicle, duration=duration or man.duration, reference=man.reference,
                   x0=hover_state(vehicle, man.position), sensors=sensors, seed=seed)
    p = write_flight_log(res, vehicle, path, "identification")
    side = sidecar_path(p)
    d = read_sidecar(side)
    d["events"] = list(d.get("events", [])) + man.events()
    d.setdefault("truth", {}).update(truth_values(vehicle))
    d["vehicle"] = {**d.get("vehicle", {}), "mass": vehicle.mass, "motor_tau": vehicle.motor_tau}
    d["params"] = {**d.get("params", {}), **ctrl.inner.params.as_dict()} \
        if hasattr(ctrl.inner.params, "as_dict") else d.get("params", {})
    write_sidecar(side, d)
    return res, p
