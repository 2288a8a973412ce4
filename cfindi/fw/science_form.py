"""Science-core form of the firmware controllers: NED measurements/references <-> firmware units.

:func:`setpoint_from_reference` and :func:`fw_inputs_from_meas` convert (via :mod:`cfindi.frames`)
and :class:`FirmwareScienceForm` gives :class:`cfindi.fw.indi.FirmwareINDI` and
:class:`cfindi.fw.pid_controller.FirmwarePID` their parameter-store check and their
Controller-protocol ``step``/``step_inplace``.
"""
from __future__ import annotations

import numpy as np

from cfindi import frames
from cfindi.control.base import (
    M_ACC, M_GYRO, M_POS, M_QUAT, M_VBAT, M_VEL, MODE_ATTITUDE, MODE_VELOCITY, N_MEAS, N_REF,
    R_PITCH, R_POS, R_ROLL, R_THRUST, R_VEL, R_YAW, PureStepMixin, flat2,
)
from cfindi.errors import ConfigError
from cfindi.fw import names as N
from cfindi.fw.indi_layout import (
    FI_VBAT, FSP_ATT, FSP_MODE, FSP_POS, FSP_THRUST, FSP_VEL, N_FI, N_FSP,
)
from cfindi.fw.params import FwParams, ParamStore


def setpoint_from_reference(ref: np.ndarray) -> np.ndarray:
    """Firmware setpoint_t (..., N_FSP) for a science-core reference (..., N_REF).

    Position mode -> like a position packet (type 7): x, y, z, yaw Abs, roll/pitch disabled.
    Velocity mode -> velocity-world packet (x, y, z Velocity; yaw Abs here, not the quirky rate).
    Attitude mode -> RPYT-like: x, y, z disabled, roll/pitch/yaw Abs [deg], thrust [motor units]
    from the reference thrust [N] with the battery-compensated map (0.12 N per motor at 65535).
    """
    r = np.asarray(ref, dtype=float)
    sp = np.zeros(r.shape[:-1] + (N_FSP,))
    mode = r[..., 13]
    pos, yaw_deg = frames.ned_position_setpoint_to_fw(r[..., R_POS], r[..., R_YAW])
    att = mode == MODE_ATTITUDE
    vel = mode == MODE_VELOCITY
    xyz = np.where(att, N.MODE_DISABLE, np.where(vel, N.MODE_VELOCITY, N.MODE_ABS))
    for i in range(3):
        sp[..., FSP_MODE + i] = xyz
    sp[..., FSP_MODE + 3] = np.where(att, N.MODE_ABS, N.MODE_DISABLE)
    sp[..., FSP_MODE + 4] = np.where(att, N.MODE_ABS, N.MODE_DISABLE)
    sp[..., FSP_MODE + 5] = N.MODE_ABS
    sp[..., FSP_POS:FSP_POS + 3] = pos
    sp[..., FSP_VEL:FSP_VEL + 3] = frames.ned_to_enu(r[..., R_VEL])
    rd, pd, _ = frames.ned_to_fw_attitude(np.stack([r[..., R_ROLL], r[..., R_PITCH],
                                                    r[..., R_YAW]], axis=-1))
    sp[..., FSP_ATT] = np.where(att, rd, 0.0)
    sp[..., FSP_ATT + 1] = np.where(att, pd, 0.0)
    sp[..., FSP_ATT + 2] = yaw_deg
    sp[..., FSP_THRUST] = np.where(att, frames.collective_thrust_to_cmd(
        r[..., R_THRUST], N.THRUST_MAX_N), 0.0)
    return sp


def fw_inputs_from_meas(meas: np.ndarray) -> np.ndarray:
    """Firmware inputs (..., N_FI) from a science-core measurement (..., N_MEAS) via frames."""
    m = flat2(meas, N_MEAS)
    fi = np.empty((m.shape[0], N_FI))
    frames.ned_state_to_fw_rows(m[:, M_POS], m[:, M_VEL], m[:, M_QUAT], m[:, M_GYRO],
                                m[:, M_ACC], N.GRAVITY_FW, fi)
    vb = m[:, M_VBAT]
    fi[:, FI_VBAT] = np.where(np.isfinite(vb), vb, N.VBAT_INIT)
    return fi.reshape(np.shape(meas)[:-1] + (N_FI,))


class FirmwareScienceForm(PureStepMixin):
    """Parameter store and Controller-protocol ``step``/``step_inplace`` of a firmware-form
    controller.

    The class provides ``tick(state, fw_in, setpoint)`` (firmware units, in place),
    ``_param_order`` (the firmware parameter names its kernel reads) and ``_pwm_slot`` (first of
    the four ``motor.m1..m4`` state slots).
    """

    _param_order: tuple[str, ...]
    _pwm_slot: int

    def __init__(self, params: ParamStore | None = None) -> None:
        self.params = params if params is not None else FwParams()
        missing = [n for n in self._param_order if n not in self.params]
        if missing:
            raise ConfigError(f"parameter store lacks {missing[:3]}...")
        self._ref_cache: tuple[np.ndarray, np.ndarray] | None = None

    def step_inplace(self, state: np.ndarray, meas: np.ndarray, ref: np.ndarray,
                     u_out: np.ndarray) -> None:
        """In-place step: converts with cfindi.frames, ticks, writes motor.m1..m4 into u_out."""
        r = flat2(ref, N_REF)
        if self._ref_cache is None or not np.array_equal(self._ref_cache[0], r):
            self._ref_cache = (r.copy(), setpoint_from_reference(r))
        tick = self.tick  # type: ignore[attr-defined]
        tick(state, fw_inputs_from_meas(meas), self._ref_cache[1])
        k = self._pwm_slot
        u_out[...] = np.asarray(state)[..., k:k + 4].reshape(u_out.shape)
