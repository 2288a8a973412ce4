"""Drive the control engineer's firmware-form kernels from the mock's setpoint and estimate.

``IndiAdapter``: ``cfindi.fw.indi_kernel`` (controllerINDI + positionControllerINDI + the output
chain of ``cfindi.fw.power``) called once per 1 kHz tick with the firmware-unit inputs
(:mod:`cfindi.fw.indi_layout`). Its parameter vector is the live ``vehicle.ctrl_prm``
(updated by param writes), so gains act at the next tick while ``filt_cutoff`` only acts in
``fw_init_kernel`` (a controller switch), exactly as on board.
"""
from __future__ import annotations

import numpy as np

from cfindi import frames
from cfindi.dynamics.rotations import quat_to_euler
from cfindi.fw import indi_layout as L
from cfindi.fw import names as N
from cfindi.fw.indi_kernel import N_PRM, fw_init_kernel, fw_tick_kernel

#: Names of the kernel's parameter vector, in order (INDI params, then PID position params).
PRM_NAMES: tuple[str, ...] = N.INDI_PARAM_NAMES + tuple(p.name for p in N.PID_POS_PARAMS)
assert len(PRM_NAMES) == N_PRM


def fw_inputs(sensed, out: np.ndarray) -> np.ndarray:
    """Firmware state/sensor inputs (ENU, FLU, deg, legacy pitch, g) from the NED/FRD estimate."""
    out[L.FI_POS:L.FI_POS + 3] = frames.ned_to_enu(sensed.pos)
    out[L.FI_VEL:L.FI_VEL + 3] = frames.ned_to_enu(sensed.vel)
    r, p, y = frames.ned_to_fw_attitude(quat_to_euler(sensed.quat))
    out[L.FI_ATT], out[L.FI_ATT + 1], out[L.FI_ATT + 2] = r, p, y
    out[L.FI_GYRO:L.FI_GYRO + 3] = frames.frd_to_gyro_fw(sensed.gyro)
    out[L.FI_ACC:L.FI_ACC + 3] = frames.frd_to_acc_fw(sensed.acc)
    out[L.FI_VBAT] = sensed.vbat
    return out


def fw_setpoint(sp, out: np.ndarray) -> np.ndarray:
    """setpoint_t vector from a :class:`mock.setpoint.Setpoint`."""
    out[L.FSP_MODE:L.FSP_MODE + 6] = (sp.mode_x, sp.mode_y, sp.mode_z, sp.mode_roll,
                                      sp.mode_pitch, sp.mode_yaw)
    out[L.FSP_POS:L.FSP_POS + 3] = sp.position
    out[L.FSP_VEL:L.FSP_VEL + 3] = sp.velocity
    out[L.FSP_ATT:L.FSP_ATT + 3] = sp.attitude
    out[L.FSP_RATE:L.FSP_RATE + 3] = sp.attitude_rate
    out[L.FSP_THRUST] = sp.thrust
    out[L.FSP_VEL_BODY] = 1.0 if sp.velocity_body else 0.0
    return out


class IndiAdapter:
    """stabilizer.controller = 3."""

    def __init__(self, vehicle) -> None:
        self.v = vehicle
        self.st = np.zeros(L.N_FS)
        self.inp = np.zeros(L.N_FI)
        self.sp = np.zeros(L.N_FSP)
        self._sp_obj = None
        self.reset()

    def reset(self) -> None:
        """controllerINDIInit (the supply-voltage filter restarts at 4.2 V as at boot)."""
        self.st[:] = 0.0
        fw_init_kernel(self.st, self.v.ctrl_prm, N.VBAT_INIT)
        self._sp_obj = None

    def step(self, sp, sensed) -> tuple[list[int], list[int]]:
        if sp is not self._sp_obj:
            fw_setpoint(sp, self.sp)
            self._sp_obj = sp
        fw_inputs(sensed, self.inp)
        fw_tick_kernel(self.st, self.v.ctrl_prm, self.inp, self.sp)
        pwm = self.st[L.FS_PWM:L.FS_PWM + 4]
        req = self.st[L.FS_MREQ:L.FS_MREQ + 4]
        return [int(x) for x in pwm], [int(x) for x in req]

    @property
    def thrust(self) -> float:
        return float(self.st[L.FS_CTRL])

    def output(self, name: str) -> float:
        i = ("cmd_thrust", "cmd_roll", "cmd_pitch", "cmd_yaw").index(name)
        return float(self.st[L.FS_CTRL + i])

    def log_value(self, name: str) -> float:
        slot = L.LOG_SLOT.get(name)
        return 0.0 if slot is None else float(self.st[slot])
