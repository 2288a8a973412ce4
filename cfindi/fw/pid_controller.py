"""Firmware PID baseline (``stabilizer.controller = 1``) behind the same two interfaces as
:class:`cfindi.fw.indi.FirmwareINDI`: firmware units (``tick``) and the Controller protocol
(NED measurements/references -> PWM ratios). Gains: ``names.PID_PARAMS`` (CF2 defaults).
"""
from __future__ import annotations

import numpy as np

from cfindi.control.base import OUTPUT_PWM, flat2
from cfindi.errors import ConfigError
from cfindi.fw import names as N
from cfindi.fw import pid as P
from cfindi.fw.indi_layout import N_FI, N_FSP
from cfindi.fw.science_form import FirmwareScienceForm

PID_PARAM_ORDER: tuple[str, ...] = tuple(p.name for p in N.PID_PARAMS)

#: controller.* log names (controller_pid.c LOG_GROUP controller) -> state slot
_LOG = {"controller.cmd_thrust": P.PS_CTRL, "controller.cmd_roll": P.PS_CTRL + 1,
        "controller.cmd_pitch": P.PS_CTRL + 2, "controller.cmd_yaw": P.PS_CTRL + 3,
        "controller.actuatorThrust": P.PS_ACTTHRUST, "controller.roll": P.PS_ATTDES,
        "controller.pitch": P.PS_ATTDES + 1, "controller.yaw": P.PS_ATTDES + 2,
        "controller.rollRate": P.PS_RATEDES, "controller.pitchRate": P.PS_RATEDES + 1,
        "controller.yawRate": P.PS_RATEDES + 2, "stabilizer.thrust": P.PS_CTRL}
for _i in range(4):
    _LOG[f"motor.m{_i + 1}"] = P.PS_PWM + _i
    _LOG[f"motor.m{_i + 1}req"] = P.PS_MREQ + _i


class FirmwarePID(FirmwareScienceForm):
    """Cascaded PID position/velocity (100 Hz) -> attitude/rate (500 Hz) -> legacy mixer."""

    name = "fw-pid"
    output = OUTPUT_PWM
    rate_hz = float(N.MAIN_LOOP_RATE)
    n_state = P.N_PS
    _pwm_slot = P.PS_PWM
    _param_order = PID_PARAM_ORDER  #: what FirmwareScienceForm.__init__ checks the store holds

    def init(self, batch_shape: tuple[int, ...] = (), meas: np.ndarray | None = None,
             vbat: float = N.VBAT_INIT) -> np.ndarray:
        """controllerPidInit() state (the first tick resets every PID to the measured state)."""
        S = np.zeros(tuple(batch_shape) + (P.N_PS,))
        for row in S.reshape(-1, P.N_PS):
            P.pid_init_kernel(row, vbat)
        return S

    def tick(self, state: np.ndarray, fw_in: np.ndarray, setpoint: np.ndarray) -> None:
        """One 1 kHz step in place, firmware units (layouts of cfindi.fw.indi_layout)."""
        S = state.reshape(-1, P.N_PS)
        fi = flat2(fw_in, N_FI)
        sp = flat2(setpoint, N_FSP)
        prm = self.params.vector(PID_PARAM_ORDER)
        for k in range(S.shape[0]):
            P.pid_tick_kernel(S[k], prm, fi[k if fi.shape[0] > 1 else 0],
                              sp[k if sp.shape[0] > 1 else 0])

    @staticmethod
    def pwm(state: np.ndarray) -> np.ndarray:
        """``motor.m1..m4`` (..., 4) uint16."""
        return np.asarray(state)[..., P.PS_PWM:P.PS_PWM + 4].astype(np.uint16)

    @staticmethod
    def control(state: np.ndarray) -> np.ndarray:
        """control_t (..., 4): thrust, roll, pitch, yaw."""
        return np.asarray(state)[..., P.PS_CTRL:P.PS_CTRL + 4].copy()

    @staticmethod
    def log_value(state: np.ndarray, name: str) -> np.ndarray | float:
        """A ``controller.*``, ``motor.*`` or ``stabilizer.thrust`` value from ``state``."""
        if name not in _LOG:
            raise ConfigError(f"unknown log variable {name!r}")
        return np.asarray(state)[..., _LOG[name]]

    # step() / step_inplace() (Controller protocol, PWM (..., 4) out): FirmwareScienceForm.

    def log(self, state: np.ndarray) -> dict[str, np.ndarray]:
        """All controller.*/motor.* signals by firmware name."""
        return {n: np.asarray(state)[..., i] for n, i in _LOG.items()}
