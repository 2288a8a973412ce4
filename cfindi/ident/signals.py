"""Signal preparation shared by the estimators: log columns -> SI arrays on a uniform grid,
the controller's filter H and actuator model A' (from cfindi.control), derivatives.

Column choice (firmware names, first present wins):

* body rates: ``gyro.x/y/z`` [deg/s FLU] or ``stateEstimateZ.rateRoll/ratePitch/rateYaw``;
* legacy mixer inputs [motor units]: ``ctrlINDI.cmd_roll/pitch/yaw`` (INDI flights) or
  ``controller.cmd_roll/pitch/yaw`` (PID flights); the mixer is the same for both, so the
  effectiveness per unit is controller-independent;
* collective thrust command [motor units]: ``ctrlINDI.cmd_thrust``, ``controller.cmd_thrust``,
  ``stabilizer.thrust``;
* specific force: ``acc.x/y/z`` [g FLU];
* without command columns: the commands reconstructed from motor PWM (``motor.m*`` or
  ``pwm.m*_pwm`` with ``pm.vbat``/``pm.vbatMV``) by :mod:`cfindi.ident.motors`
  (``derived.cmd_*``); logged commands are preferred when present.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cfindi import frames
from scipy.signal import lfilter

from cfindi.control.filters import actuator_alpha, butterworth2_fw_coeffs, lowpass2_filter
from cfindi.errors import EstimationError, LogFormatError
from cfindi.fw import ident_names as FN
from cfindi.fw import names as _fwn
from cfindi.logs import FlightLog

GYRO = (FN.GYRO, FN.STATE_Z_RATES)
CMD_RPY = (FN.CMD_RPY_INDI, FN.CMD_RPY_PID, FN.DERIVED_RPY)
CMD_THRUST = (FN.CMD_THRUST_INDI, FN.CMD_THRUST_PID, FN.THRUST, FN.DERIVED_THRUST)
ACC = FN.ACC_BODY
ACT_DYN = FN.ACT_DYN
#: firmware INDI rate [Hz] (ATTITUDE_RATE; act_dyn α and g2 are per 2 ms step)
FW_RATE_HZ = float(_fwn.ATTITUDE_RATE)
#: firmware default act_dyn_* (controller_indi.h, via cfindi.fw.names)
FW_ACT_DYN_DEFAULT = float(_fwn.PARAM_BY_NAME[FN.ACT_DYN[0]].default)
#: the firmware's 9.81 [m/s^2] (acc.* are in these g)
GRAVITY = float(_fwn.GRAVITY_FW)


def ensure_commands(log: FlightLog, vbat_filtered: bool = True
                    ) -> tuple[FlightLog, dict | None, list[str]]:
    """``log`` itself if it has logged commands, else a copy with commands reconstructed from
    motor PWM (``vbat_filtered``: see cfindi.ident.motors.motor_commands); also the
    reconstruction's description (or None) and its warnings."""
    if any(all(n in log for n in g) for g in CMD_RPY[:2]):
        return log, None, []
    from cfindi.ident.motors import add_motor_commands, pwm_columns

    if pwm_columns(log) is None:
        return log, None, []
    out, info = add_motor_commands(log, vbat_filtered)
    return out, info.to_dict(), list(info.warnings)


def segment_rows(seg, trim_s: float) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
    """(segment index, t, X, keep) per segment; ``keep`` drops ``trim_s`` [s] at both ends
    (filter and actuator-model start-up after every gap)."""
    out = []
    for i, (t, X) in enumerate(seg.segments):
        keep = (t >= t[0] + trim_s) & (t <= t[-1] - trim_s)
        out.append((i, t, X, keep))
    return out


def pick(log: FlightLog, groups: tuple[tuple[str, ...], ...], what: str) -> tuple[str, ...]:
    """The first group of column names fully present in ``log`` (else a clear error)."""
    for g in groups:
        if all(n in log for n in g):
            return g
    alts = " or ".join("(" + ", ".join(g) + ")" for g in groups)
    raise LogFormatError(f"{log.path or 'log'}: no {what} columns; need {alts}")


def pick_one(log: FlightLog, names: tuple[str, ...], what: str) -> str:
    """The first of ``names`` present in ``log``."""
    c = log.first_present(*names)
    if c is None:
        raise LogFormatError(f"{log.path or 'log'}: no {what} column; need one of "
                             f"{', '.join(names)}")
    return c


def body_rates(name_group: tuple[str, ...], X: np.ndarray) -> np.ndarray:
    """(N, 3) FRD body rates [rad/s] from the chosen rate columns (via cfindi.frames)."""
    if tuple(name_group) == FN.GYRO:
        return frames.gyro_fw_to_frd(X)
    return frames.state_z_rates_to_frd(X)


def check_finite(X: np.ndarray, names: tuple[str, ...] | list[str], where: str) -> None:
    """Raise LogFormatError naming the columns that hold NaN/inf inside the analysed window."""
    bad = [n for n, col in zip(names, np.asarray(X).T) if not np.all(np.isfinite(col))]
    if bad:
        raise LogFormatError(f"{where}: NaN or inf values inside the analysed window in "
                             + ", ".join(bad))


def check_duration(t: np.ndarray, min_s: float, what: str) -> None:
    """Raise EstimationError if the analysed window is shorter than ``min_s`` [s]."""
    dur = float(t[-1] - t[0]) if t.size > 1 else 0.0
    if dur < min_s:
        raise EstimationError(f"log too short for {what}: {dur:.2f} s of data, need at least "
                              f"{min_s:.1f} s")


def tau_from_alpha(alpha: float, rate_hz: float = FW_RATE_HZ) -> float:
    """Time constant [s] of the ZOH first-order model with pole parameter α at ``rate_hz``."""
    if not (0.0 < alpha < 1.0):
        raise EstimationError(f"actuator α must be in (0, 1), got {alpha}")
    return -1.0 / (rate_hz * math.log(1.0 - alpha))


def alpha_from_tau(tau: float, rate_hz: float = FW_RATE_HZ) -> float:
    """α = 1 − exp(−Ts/τ) at ``rate_hz`` (firmware ``act_dyn_*`` at 500 Hz)."""
    if not (tau > 0.0 and math.isfinite(tau)):
        raise EstimationError(f"actuator time constant must be > 0, got {tau}")
    return 1.0 - math.exp(-1.0 / (rate_hz * tau))


def actuator_tau_for(log: FlightLog, tau: float | None, axis: int = 0) -> tuple[float, str]:
    """Actuator τ [s] to use: ``tau`` if given, else the log's act_dyn parameter, else default."""
    if tau is not None:
        return float(tau), "given"
    a = log.meta.params.get(ACT_DYN[axis])
    if a is not None:
        return tau_from_alpha(float(a)), f"log parameter {ACT_DYN[axis]} = {a}"
    return tau_from_alpha(FW_ACT_DYN_DEFAULT), f"firmware default act_dyn = {FW_ACT_DYN_DEFAULT}"


def lag(tau: float, ts: float, u: np.ndarray, axis: int = 0) -> np.ndarray:
    """cfindi.control.filters.actuator_filter (y[n+1] = y[n] + α(u[n] − y[n]), y[0] = 0) along
    ``axis`` (time; default 0) as one scipy ``lfilter`` call (the loop there costs ~8 ms per
    30 000 samples; the bootstrap and the RPM τ search call it hundreds of times)."""
    a = actuator_alpha(tau, ts)
    return lfilter([0.0, a], [1.0, -(1.0 - a)], np.asarray(u, dtype=float), axis=axis)


@dataclass(frozen=True)
class Prep:
    """Filtering/differentiation settings: H cutoff [Hz] and sample rate [Hz]."""

    rate_hz: float
    cutoff_hz: float = 8.0

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz

    def H(self, x: np.ndarray) -> np.ndarray:
        """The firmware's 2nd-order Butterworth along axis 0, started at steady state."""
        x = np.asarray(x, dtype=float)
        x0 = x[:1]
        return lowpass2_filter(butterworth2_fw_coeffs(self.cutoff_hz, self.dt), x - x0) + x0

    def A(self, u: np.ndarray, tau: float) -> np.ndarray:
        """Actuator model A'(z) (ZOH first-order lag, τ [s]) along axis 0, started at u[0]."""
        u = np.asarray(u, dtype=float)
        return lag(tau, self.dt, u - u[:1]) + u[:1]

    def D(self, x: np.ndarray) -> np.ndarray:
        """Time derivative [1/s] along axis 0 (central differences)."""
        return np.gradient(np.asarray(x, dtype=float), self.dt, axis=0)
