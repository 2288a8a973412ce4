"""The mock's onboard controllers: :class:`cfindi.fw.indi.FirmwareINDI` (INDI) and
:class:`cfindi.fw.pid_controller.FirmwarePID` (PID), driven from the mock's setpoint and estimate.

``make_controller(value, vehicle, adapters) -> (adapter, kind)``: ``value`` is the requested
``stabilizer.controller``; 0 (auto) and unknown values select PID, as the firmware does. An
adapter runs its firmware-form controller's ``tick`` once per 1 kHz stabilizer step on a state
vector that lives as long as the vehicle is powered; ``switch_init`` is the firmware's controller
init on a switch. Both controllers read the mock's one parameter store
(:class:`cfindi.fw.params.ParamStore`, ``Policy.FIRMWARE``: a NaN or a 0 is stored as written)
through its ``vector``, so gains act at the next tick while ``filt_cutoff`` only acts in the
init (a controller switch), as on board.
"""
from __future__ import annotations

import abc
import math
from collections.abc import Iterable

import numpy as np

from cfindi import frames
from cfindi.fw import indi_layout as L
from cfindi.fw import names as N
from cfindi.fw import pid as P
from cfindi.fw.indi import FirmwareINDI
from cfindi.fw.pid_controller import FirmwarePID
from cfindi.fw.params import ParamStore
from cfindi.fw.toc import CONTROLLER_INDI, CONTROLLER_PID


def fw_inputs(sensed, out: np.ndarray) -> np.ndarray:
    """Firmware state/sensor inputs (ENU, FLU, deg, legacy pitch, g) from the NED/FRD estimate,
    through ``cfindi.frames.ned_state_to_fw_rows`` (numba); ``out`` is (1, N_FI)."""
    frames.ned_state_to_fw_rows(sensed.pos2, sensed.vel2, sensed.quat2, sensed.gyro2,
                                sensed.acc2, N.GRAVITY_FW, out)
    out[0, L.FI_VBAT] = sensed.vbat
    return out


def fw_setpoint(sp, out: np.ndarray) -> np.ndarray:
    """setpoint_t vector from a :class:`cfindi.mock.setpoint.Setpoint`."""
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
    """Common tick: setpoint vector cached per setpoint object, inputs, controller, outputs."""

    N_STATE = L.N_FS
    PWM, MREQ, CTRL, STEP, VBATF = L.FS_PWM, L.FS_MREQ, L.FS_CTRL, L.FS_STEP, L.FS_VBATF

    def __init__(self, vehicle, ctrl) -> None:
        self.v = vehicle
        self.ctrl = ctrl  #: the firmware-form controller (cfindi.fw)
        self.st = np.zeros(self.N_STATE)
        self.inp2 = np.zeros((1, L.N_FI))
        self.inp = self.inp2[0]
        self.sp = np.zeros(L.N_FSP)
        self._sp_obj = None
        self.reset()

    @abc.abstractmethod
    def reset(self) -> None:
        """Power-on state (every static variable of the controller zero) + its init."""

    @abc.abstractmethod
    def switch_init(self, vbat_f: float) -> None:
        """The firmware's controller init on a ``stabilizer.controller`` switch: only what that
        init resets; the controller's other static variables keep their values. ``vbat_f`` is
        the stabilizer's supply-voltage filter (one on board, carried over from the last
        controller)."""

    @property
    def vbat_f(self) -> float:
        """The filtered supply voltage this state holds [V]."""
        return float(self.st[self.VBATF])

    def step(self, sp, sensed, tick: int) -> tuple[list[int], list[int]]:
        """One controller call at stabilizer tick ``tick`` (1, 2, ... since boot; the kernels
        count it themselves, so it is handed over as the count before this call)."""
        self.st[self.STEP] = tick - 1
        if sp is not self._sp_obj:
            fw_setpoint(sp, self.sp)
            self._sp_obj = sp
        fw_inputs(sensed, self.inp2)
        self.ctrl.tick(self.st, self.inp, self.sp)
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

    def __init__(self, vehicle, params: ParamStore) -> None:
        super().__init__(vehicle, FirmwareINDI(params))

    def reset(self) -> None:
        """Boot: zero state + controllerINDIInit (the supply-voltage filter starts at 4.2 V)."""
        self.st[:] = 0.0
        self.ctrl.reinit(self.st, N.VBAT_INIT)
        self._sp_obj = None

    def switch_init(self, vbat_f: float) -> None:
        """controllerINDIInit: ν, u_act, u_in, the filters and the position PID only;
        T_inner, actuatorThrust, attitudeDesired, du keep their values."""
        self.st[L.FS_VBATF] = vbat_f
        self.ctrl.reinit(self.st, vbat_f)
        self._sp_obj = None

    def log_value(self, name: str) -> float:
        """A ``ctrlINDI.*``/``posCtrlIndi.*`` log."""
        return float(self.ctrl.log_value(self.st, name))


class PidAdapter(_Adapter):
    """stabilizer.controller = 1 (the firmware's default controller)."""

    N_STATE = P.N_PS
    PWM, MREQ, CTRL, STEP, VBATF = P.PS_PWM, P.PS_MREQ, P.PS_CTRL, P.PS_STEP, P.PS_VBATF

    def __init__(self, vehicle, params: ParamStore) -> None:
        super().__init__(vehicle, FirmwarePID(params))

    def reset(self) -> None:
        """Boot: zero state + controllerPidInit."""
        self.st[:] = self.ctrl.init(vbat=N.VBAT_INIT)
        self._sp_obj = None

    def switch_init(self, vbat_f: float) -> None:
        """controllerPidInit = attitudeControllerInit + positionControllerInit: the PIDs'
        integrals and memories; attitudeDesired, rateDesired, actuatorThrust are kept."""
        self.st[P.PS_POS:P.PS_ATTDES] = 0.0
        self.st[P.PS_VBATF] = vbat_f
        self._sp_obj = None

    def log_value(self, name: str) -> float:
        return 0.0  # the INDI groups are not updated while PID flies (as in the firmware)

    def controller_log(self, var: str) -> float:
        """controller_pid.c ``controller.*`` log group from this state and the last inputs."""
        if var in ("r_roll", "r_pitch", "r_yaw", "accelz"):
            g = self.inp[L.FI_GYRO:L.FI_GYRO + 3]  # deg/s FLU as sensorData.gyro
            return {"r_roll": math.radians(g[0]), "r_pitch": -math.radians(g[1]),
                    "r_yaw": math.radians(g[2]), "accelz": float(self.inp[L.FI_ACC + 2])}[var]
        return float(self.ctrl.log_value(self.st, "controller." + var))


def make_controller(value: int, vehicle, adapters: dict | None = None):
    """Adapter for ``stabilizer.controller = value`` and the value the firmware reports.

    ``adapters`` (kind -> adapter) holds the ones already built: a controller's state is
    created once per power-on, as the firmware's static variables.
    """
    kind = CONTROLLER_INDI if value == CONTROLLER_INDI else CONTROLLER_PID  # auto/unknown: PID
    adapters = {} if adapters is None else adapters
    if kind not in adapters:
        adapters[kind] = (PidAdapter(vehicle, vehicle.params) if kind == CONTROLLER_PID
                          else IndiAdapter(vehicle, vehicle.params))
    return adapters[kind], kind


def indi_params() -> tuple[N.FwParam, ...]:
    """The INDI and PID params of the onboard controllers (fw/names.py, with their sources)."""
    return N.INDI_PARAMS + N.PID_PARAMS


def indi_log_vars(vehicle) -> list[tuple[str, str, object]]:
    """(name, ctype, getter) of every ctrlINDI.*/posCtrlIndi.* log variable (fw/names.py)."""
    return [(lv.name, lv.ctype, (lambda n: lambda: vehicle.controller.log_value(n)
                                 if vehicle.controller else 0.0)(lv.name))
            for lv in N.INDI_LOGS]


def warm_kernels(vehicle, kinds: Iterable[int] = (CONTROLLER_INDI, CONTROLLER_PID)) -> None:
    """Load/compile BOTH onboard controllers' kernels on scratch state (no effect on ``vehicle``).

    Without it the first ``stabilizer.controller`` switch compiles the other kernel on the
    server's loop thread (seconds on a cold numba cache), and the param write that caused it
    times out at the client.
    """
    for kind in kinds:
        scratch, _ = make_controller(kind, vehicle, {})
        scratch.ctrl.tick(scratch.st, scratch.inp, scratch.sp)
        scratch.switch_init(scratch.vbat_f)
