"""Drive the firmware-form kernels (cfindi.fw) from the mock's setpoint and estimate.

``IndiAdapter``: ``cfindi.fw.indi_kernel`` (controllerINDI + positionControllerINDI + the output
chain of ``cfindi.fw.power``); ``PidAdapter``: ``cfindi.fw.pid.pid_tick_kernel`` (controllerPid
with the position/velocity/attitude/rate PIDs and the same output chain). Both are called once
per 1 kHz tick with the firmware-unit inputs (:mod:`cfindi.fw.indi_layout`). Their parameter
vectors are live (:class:`LiveParams`, updated by every param write), so gains act at the next
tick while ``filt_cutoff`` only acts in ``fw_init_kernel`` (a controller switch), as on board.
"""
from __future__ import annotations

import abc

import numpy as np

from cfindi import frames
from cfindi.fw import indi_layout as L
from cfindi.fw import names as N
from cfindi.fw import pid as P
from cfindi.fw.indi_kernel import N_PRM, fw_init_kernel, fw_tick_kernel

#: Names of the INDI kernel's parameter vector (INDI params, then PID position params).
PRM_NAMES: tuple[str, ...] = N.INDI_PARAM_NAMES + tuple(p.name for p in N.PID_POS_PARAMS)
#: Names of the PID kernel's parameter vector.
PID_PRM_NAMES: tuple[str, ...] = tuple(p.name for p in N.PID_PARAMS)
assert len(PRM_NAMES) == N_PRM


class LiveParams:
    """A float64 vector of params (in ``names`` order) kept equal to the store's values."""

    def __init__(self, store, names: tuple[str, ...]) -> None:
        self.vec = np.array([float(store.get(n)) for n in names])
        for i, n in enumerate(names):
            store.on_change(n, lambda e, i=i: self.vec.__setitem__(i, float(e.value)))


def fw_inputs(sensed, out: np.ndarray) -> np.ndarray:
    """Firmware state/sensor inputs (ENU, FLU, deg, legacy pitch, g) from the NED/FRD estimate,
    through ``cfindi.frames.ned_state_to_fw_rows`` (numba); ``out`` is (1, N_FI)."""
    frames.ned_state_to_fw_rows(sensed.pos2, sensed.vel2, sensed.quat2, sensed.gyro2,
                                sensed.acc2, N.GRAVITY_FW, out)
    out[0, L.FI_VBAT] = sensed.vbat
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


class _Adapter(abc.ABC):
    """Common tick: setpoint vector cached per setpoint object, inputs, kernel, outputs."""

    N_STATE = L.N_FS
    PWM, MREQ, CTRL = L.FS_PWM, L.FS_MREQ, L.FS_CTRL

    def __init__(self, vehicle, prm: np.ndarray) -> None:
        self.v = vehicle
        self.prm = prm
        self.st = np.zeros(self.N_STATE)
        self.inp2 = np.zeros((1, L.N_FI))
        self.inp = self.inp2[0]
        self.sp = np.zeros(L.N_FSP)
        self._sp_obj = None
        self.reset()

    @abc.abstractmethod
    def reset(self) -> None:
        """(Re)initialise the controller state, as the firmware's controller init."""

    @abc.abstractmethod
    def _tick(self) -> None:
        """Run the controller kernel once on ``self.inp`` / ``self.sp``."""

    def step(self, sp, sensed) -> tuple[list[int], list[int]]:
        if sp is not self._sp_obj:
            fw_setpoint(sp, self.sp)
            self._sp_obj = sp
        fw_inputs(sensed, self.inp2)
        self._tick()
        st = self.st
        p, r = self.PWM, self.MREQ
        return ([int(st[p]), int(st[p + 1]), int(st[p + 2]), int(st[p + 3])],
                [int(st[r]), int(st[r + 1]), int(st[r + 2]), int(st[r + 3])])

    @property
    def thrust(self) -> float:
        return float(self.st[self.CTRL])

    def output(self, name: str) -> float:
        i = ("cmd_thrust", "cmd_roll", "cmd_pitch", "cmd_yaw").index(name)
        return float(self.st[self.CTRL + i])


class IndiAdapter(_Adapter):
    """stabilizer.controller = 3."""

    def reset(self) -> None:
        """controllerINDIInit (the supply-voltage filter restarts at 4.2 V as at boot)."""
        self.st[:] = 0.0
        fw_init_kernel(self.st, self.prm, N.VBAT_INIT)
        self._sp_obj = None

    def _tick(self) -> None:
        fw_tick_kernel(self.st, self.prm, self.inp, self.sp)

    def log_value(self, name: str) -> float:
        slot = L.LOG_SLOT.get(name)
        return 0.0 if slot is None else float(self.st[slot])


class PidAdapter(_Adapter):
    """stabilizer.controller = 1 (the firmware's default controller)."""

    N_STATE = P.N_PS
    PWM, MREQ, CTRL = P.PS_PWM, P.PS_MREQ, P.PS_CTRL

    def reset(self) -> None:
        P.pid_init_kernel(self.st, N.VBAT_INIT)
        self._sp_obj = None

    def _tick(self) -> None:
        P.pid_tick_kernel(self.st, self.prm, self.inp, self.sp)

    def log_value(self, name: str) -> float:
        return 0.0  # the INDI groups are not updated while PID flies (as in the firmware)


def warm_kernels(vehicle) -> None:
    """Load/compile BOTH onboard controllers' kernels on scratch state (no effect on ``vehicle``).

    Without it the first ``stabilizer.controller`` switch compiles the other kernel on the
    server's loop thread (seconds on a cold numba cache), and the param write that caused it
    times out at the client.
    """
    for cls, prm in ((IndiAdapter, vehicle.indi_prm.vec), (PidAdapter, vehicle.pid_prm.vec)):
        scratch = cls(vehicle, prm.copy())
        scratch._tick()
