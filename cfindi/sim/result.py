"""SimResult: time histories of a closed-loop simulation (with units), exit status, export."""
from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cfindi.dynamics.rotations import quat_to_euler, tilt_angle
from cfindi.errors import ConfigError
from cfindi.sim.status import ExitStatus


#: Units of the recorded arrays (frames: world NED, body FRD).
UNITS: dict[str, str] = {
    "t": "s", "pos": "m (NED)", "vel": "m/s (NED)", "quat": "- [qx,qy,qz,qw] body FRD->NED",
    "euler": "rad (roll, pitch, yaw ZYX)", "rates": "rad/s (FRD)", "rotor": "rad/s",
    "u": "controller output (rad/s or PWM ratio, see u_unit)", "rotor_cmd": "rad/s",
    "acc": "m/s^2 (NED kinematic, true)", "sf": "m/s^2 (FRD specific force, true)",
    "ref_pos": "m (NED)", "ref_yaw": "rad", "meas": "controller layout cfindi.control.base",
    "dist": "plant disturbance vector (cfindi.dynamics.state)",
}


@dataclass
class SimResult:
    """Histories with a leading time axis: arrays (n_t, *batch, k). ``status`` is (*batch)."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    rotor_cmd: np.ndarray
    ref: np.ndarray
    meas: np.ndarray
    sf: np.ndarray
    dist: np.ndarray
    status: np.ndarray
    status_time: np.ndarray
    x_final: np.ndarray
    ctrl: dict[str, np.ndarray] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    # ----- derived -----------------------------------------------------------------------------
    @property
    def batch_shape(self) -> tuple[int, ...]:
        return tuple(self.status.shape)

    @property
    def pos(self) -> np.ndarray:
        return self.x[..., 0:3]

    @property
    def vel(self) -> np.ndarray:
        return self.x[..., 3:6]

    @property
    def quat(self) -> np.ndarray:
        return self.x[..., 6:10]

    @property
    def rates(self) -> np.ndarray:
        return self.x[..., 10:13]

    @property
    def rotor(self) -> np.ndarray:
        return self.x[..., 13:17]

    @property
    def euler(self) -> np.ndarray:
        return quat_to_euler(self.quat)

    @property
    def tilt(self) -> np.ndarray:
        return tilt_angle(self.quat)

    @property
    def acc(self) -> np.ndarray:
        """True kinematic acceleration, NED [m/s^2]: R(q) sf + g e_z."""
        from cfindi.dynamics.rotations import quat_to_rotmat

        g = float(self.info.get("gravity", 9.81))
        a = np.einsum("...ij,...j->...i", quat_to_rotmat(self.quat), self.sf)
        a[..., 2] += g
        return a

    @property
    def ref_pos(self) -> np.ndarray:
        return self.ref[..., 0:3]

    @property
    def overall_status(self) -> ExitStatus:
        return ExitStatus(int(self.status.max())) if self.status.size else ExitStatus.COMPLETE

    def vehicle(self, i: int | tuple[int, ...]) -> "SimResult":
        """The result of one vehicle of a batch (index into the batch shape)."""
        idx = i if isinstance(i, tuple) else (i,)
        if not self.batch_shape:
            return self
        sel = (slice(None), *idx)

        def pick(a: np.ndarray) -> np.ndarray:  # ref/dist may be shared by the whole batch
            return a[sel] if a.ndim == len(self.batch_shape) + 2 else a

        return SimResult(t=self.t, x=self.x[sel], u=self.u[sel], rotor_cmd=self.rotor_cmd[sel],
                         ref=pick(self.ref), meas=self.meas[sel], sf=self.sf[sel],
                         dist=pick(self.dist), status=self.status[idx],
                         status_time=self.status_time[idx], x_final=self.x_final[idx],
                         ctrl={k: v[sel] for k, v in self.ctrl.items()}, info=dict(self.info))

    # ----- export ------------------------------------------------------------------------------
    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns (single vehicle) with units in the names: ``"pos_n [m]"``."""
        if self.batch_shape:
            raise ConfigError("columns()/to_csv() need a single vehicle: use result.vehicle(i)")
        cols: dict[str, np.ndarray] = {"t [s]": self.t}
        for k, ax in enumerate("ned"):
            cols[f"pos_{ax} [m]"] = self.pos[:, k]
        for k, ax in enumerate("ned"):
            cols[f"vel_{ax} [m/s]"] = self.vel[:, k]
        acc = self.acc
        for k, ax in enumerate("ned"):
            cols[f"acc_{ax} [m/s^2]"] = acc[:, k]
        eul = self.euler
        for k, ax in enumerate(("roll", "pitch", "yaw")):
            cols[f"{ax} [rad]"] = eul[:, k]
        for k, ax in enumerate("xyzw"):
            cols[f"q{ax} [-]"] = self.quat[:, k]
        for k, ax in enumerate("pqr"):
            cols[f"{ax} [rad/s]"] = self.rates[:, k]
        for j in range(4):
            cols[f"rotor_m{j + 1} [rad/s]"] = self.rotor[:, j]
        uu = self.info.get("u_unit", "")
        for j in range(4):
            cols[f"u_m{j + 1} [{uu}]"] = self.u[:, j]
            cols[f"rotor_cmd_m{j + 1} [rad/s]"] = self.rotor_cmd[:, j]
        for k, ax in enumerate("ned"):
            cols[f"ref_pos_{ax} [m]"] = self.ref[:, k]
        cols["ref_yaw [rad]"] = self.ref[:, 9]
        names = ("gyro_p [rad/s]", "gyro_q [rad/s]", "gyro_r [rad/s]", "acc_x [m/s^2]",
                 "acc_y [m/s^2]", "acc_z [m/s^2]")
        for k, name in enumerate(names):
            cols[f"meas_{name}"] = self.meas[:, 10 + k]
        cols["extra_mass [kg]"] = self.dist[:, 6]
        for k, ax in enumerate("ned"):
            cols[f"wind_{ax} [m/s]"] = self.dist[:, 7 + k]
        for name, v in self.ctrl.items():
            cols[f"ctrl.{name}"] = v
        return cols

    def to_csv(self, path: str | Path) -> Path:
        """Plain CSV, one row per recorded controller tick, units in the header."""
        cols = self.columns()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        names = list(cols)
        data = np.column_stack([np.asarray(cols[n], float) for n in names])
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(names)
            for row in data:
                w.writerow([f"{v:.9g}" for v in row])
        return path

    def to_npz(self, path: str | Path) -> Path:
        """All arrays (any batch) as a compressed NPZ; ``info``/units as JSON strings."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: getattr(self, k) for k in ("t", "x", "u", "rotor_cmd", "ref", "meas", "sf",
                                                "dist", "status", "status_time", "x_final")}
        arrays.update({f"ctrl.{k}": v for k, v in self.ctrl.items()})
        np.savez_compressed(path, info=json.dumps(self.info, default=str),
                            units=json.dumps(UNITS), **arrays)
        return path

    def summary(self) -> dict[str, Any]:
        """Exit status and generic figures (per vehicle lists for a batch); see metrics.py."""
        from cfindi.sim.metrics import run_summary

        return run_summary(self)
