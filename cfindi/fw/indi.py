"""Firmware-form INDI (``stabilizer.controller = 3``): the onboard controller of the mock.

Two ways to drive it (one kernel, :mod:`cfindi.fw.indi_kernel`):

* firmware units (the mock): ``ctrl.tick(state, fw_in, setpoint)`` once per 1 kHz stabilizer
  step with ``fw_in`` (..., N_FI) = state_t/sensorData_t/battery and ``setpoint`` (..., N_FSP)
  = setpoint_t (layouts in :mod:`cfindi.fw.indi_layout`); then read ``ctrl.pwm(state)``
  (``motor.m1..m4``), ``ctrl.motor_req(state)``, ``ctrl.control(state)`` and
  ``ctrl.log_value(state, "ctrlINDI.du_p")``. Parameters by firmware name:
  ``ctrl.params.set("ctrlINDI.g1_p", 0.007)`` (shared :class:`FwParams` allowed). Gains act at
  the next tick; ``filt_cutoff`` only after ``ctrl.reinit(state)`` (writing
  ``stabilizer.controller``), as on board.
* science-core units (``simulate()``): the :class:`cfindi.control.base.Controller` protocol,
  NED measurements and references in, per-motor PWM ratios 0..65535 out (``output = "pwm"``),
  ``rate_hz = 1000`` (the INDI itself runs on every second call, as on board).
"""
from __future__ import annotations

import numpy as np

from cfindi.control.base import OUTPUT_PWM, flat2
from cfindi.errors import ConfigError
from cfindi.fw import names as N
from cfindi.fw.indi_kernel import N_IP, fw_init_kernel, fw_preload_in_flight_kernel, fw_tick_batch
from cfindi.fw.indi_layout import FS_CTRL, FS_MREQ, FS_PWM, FS_VBATF, LOG_SLOT, N_FI, N_FS, N_FSP
from cfindi.fw.science_form import (  # noqa: F401  (re-exported: public names of this module)
    FirmwareScienceForm, fw_inputs_from_meas, setpoint_from_reference,
)

PARAM_ORDER: tuple[str, ...] = N.INDI_PARAM_NAMES + tuple(p.name for p in N.PID_POS_PARAMS)
# the kernel's parameter vector is indexed by position: its layout must match the names
if (len(N.INDI_PARAM_NAMES) != N_IP or N.INDI_PARAM_NAMES[17] != "ctrlINDI.outerLoopActive"
        or N.INDI_PARAM_NAMES[24] != "posCtrlIndi.pq_clamping"):
    raise ImportError("cfindi.fw.names.INDI_PARAM_NAMES does not match the INDI kernel's "
                      f"parameter layout (N_IP = {N_IP}): fix one of them")

#: Extra (non-INDI-group) logs the controller provides, firmware spelling.
OUTPUT_LOGS = ("stabilizer.thrust", "motor.m1", "motor.m2", "motor.m3", "motor.m4",
               "motor.m1req", "motor.m2req", "motor.m3req", "motor.m4req")


class FirmwareINDI(FirmwareScienceForm):
    """The firmware's INDI (inner + outer + legacy PID fallback) with its output chain."""

    name = "fw-indi"
    output = OUTPUT_PWM
    rate_hz = float(N.MAIN_LOOP_RATE)
    n_state = N_FS
    _pwm_slot = FS_PWM
    _param_order = PARAM_ORDER  #: what FirmwareScienceForm.__init__ checks the store holds

    # ---------------------------------------------------------------- state ---------------
    def _prm(self) -> np.ndarray:
        return self.params.vector(PARAM_ORDER)

    def init(self, batch_shape: tuple[int, ...] = (), meas: np.ndarray | None = None,
             vbat: float = N.VBAT_INIT) -> np.ndarray:
        """State after boot + controllerINDIInit() (filters at 0, as the firmware).

        With ``meas`` (a NED measurement, what ``simulate()`` passes for a vehicle that starts in
        the air) the filters and the outer thrust chain are pre-loaded to hover instead
        (:func:`fw_preload_in_flight_kernel`, not firmware behaviour; the mock must not pass it).
        """
        S = np.zeros(tuple(batch_shape) + (N_FS,))
        self.reinit(S, vbat)
        if meas is not None:
            fi = np.broadcast_to(fw_inputs_from_meas(meas), S.shape[:-1] + (N_FI,)).reshape(-1, N_FI)
            for row, f in zip(S.reshape(-1, N_FS), fi):
                fw_preload_in_flight_kernel(row, f)
        return S

    def reinit(self, state: np.ndarray, vbat: float = N.VBAT_INIT) -> None:
        """controllerINDIInit() in place: re-creates the filters with the current filt_cutoff."""
        flat = state.reshape(-1, N_FS)
        prm = self._prm()
        for k in range(flat.shape[0]):
            fw_init_kernel(flat[k], prm, vbat)

    # ---------------------------------------------------------------- firmware units -------
    def tick(self, state: np.ndarray, fw_in: np.ndarray, setpoint: np.ndarray) -> None:
        """One 1 kHz stabilizer step in place (firmware units; see module docstring)."""
        fw_tick_batch(state.reshape(-1, N_FS), self._prm(), flat2(fw_in, N_FI),
                      flat2(setpoint, N_FSP))

    @staticmethod
    def pwm(state: np.ndarray) -> np.ndarray:
        """``motor.m1..m4`` (..., 4) as uint16."""
        return np.asarray(state)[..., FS_PWM:FS_PWM + 4].astype(np.uint16)

    @staticmethod
    def motor_req(state: np.ndarray) -> np.ndarray:
        """``motor.m1req..m4req`` (..., 4) as int32 (after battery compensation, before the cap)."""
        return np.asarray(state)[..., FS_MREQ:FS_MREQ + 4].astype(np.int32)

    @staticmethod
    def control(state: np.ndarray) -> np.ndarray:
        """control_t (..., 4): thrust (float), roll, pitch, yaw (int16 values)."""
        return np.asarray(state)[..., FS_CTRL:FS_CTRL + 4].copy()

    @staticmethod
    def log_value(state: np.ndarray, name: str) -> np.ndarray | float:
        """A ``ctrlINDI.*``/``posCtrlIndi.*`` log (or an OUTPUT_LOGS name) read from ``state``."""
        s = np.asarray(state)
        if name in LOG_SLOT:
            return s[..., LOG_SLOT[name]]
        if name == "stabilizer.thrust":
            return s[..., FS_CTRL]
        for i in range(4):
            if name == f"motor.m{i + 1}":
                return s[..., FS_PWM + i]
            if name == f"motor.m{i + 1}req":
                return s[..., FS_MREQ + i]
        raise ConfigError(f"unknown log variable {name!r}")

    def logs(self, state: np.ndarray) -> dict[str, np.ndarray]:
        """Every INDI log variable and OUTPUT_LOGS by firmware name."""
        out = {v.name: self.log_value(state, v.name) for v in N.INDI_LOGS}
        for n in OUTPUT_LOGS:
            out[n] = self.log_value(state, n)
        return out

    # ---------------------------------------------------------------- Controller protocol --
    # step() / step_inplace(): FirmwareScienceForm (PWM ratios (..., 4) float out).

    def log(self, state: np.ndarray) -> dict[str, np.ndarray]:
        """Protocol log: the firmware-named signals plus the filtered battery voltage."""
        out = self.logs(state)
        out["vbat_filtered"] = np.asarray(state)[..., FS_VBATF]
        return out
