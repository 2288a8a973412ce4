"""Motor-level inputs: reconstruct the legacy-mixer commands from logged motor PWM.

Real Crazyflie logs hold no ``ctrlINDI.cmd_*`` columns, only the four motor outputs
(``motor.m*`` or ``pwm.m*_pwm``: after the legacy mixer, the battery compensation and the cap,
cfindi.fw.power) and the battery voltage. Inverting that chain per row:

1. supply voltage as the firmware filtered it (``V ← V + 0.01·(V_bat − V)`` per 1 ms step,
   emulated at the log's own sample times);
2. battery compensation: V_motor = PWM/65535·V, f = c0 + c1·V_motor + c2·V_motor² +
   c3·V_motor³ [N per motor], command = 65535·f/THRUST_MAX (exact inverse of the Cardano root);
3. legacy mixer (m1 = T − r + p + y, m2 = T − r − p − y, m3 = T + r − p + y, m4 = T + r + p − y,
   r = roll/2, p = pitch/2): T = Σm/4, roll = (m3 + m4 − m1 − m2)/2, pitch = (m1 + m4 − m2 − m3)/2,
   yaw = (m1 − m2 + m3 − m4)/4.

Rows where a motor is at 0 (command below THRUST_MIN: not invertible) or at 65535 (the cap took
away an unknown common part) become NaN and therefore gaps. Without a battery column the PWM is
used as the command and a warning says so.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cfindi import frames
from cfindi.errors import LogFormatError
from cfindi.fw import ident_names as FN
from cfindi.fw.names import (THRUST_MAX_N, UINT16_MAX, VBAT_FILTER_ALPHA, VBAT_MIN_COMP,
                             VMOTOR2THRUST)
from cfindi.logs import FlightLog

#: firmware battery-filter rate [Hz] (the supply low-pass runs in the 1 kHz stabilizer loop)
VBAT_FILTER_RATE_HZ = 1000.0


@dataclass
class MotorInputs:
    """What :func:`add_motor_commands` did: source columns, rows lost, warnings."""

    pwm_columns: tuple[str, ...]
    vbat_column: str | None
    rows: int
    rows_not_invertible: int
    warnings: list[str] = field(default_factory=list)
    #: which voltage inverted the compensation ("firmware-filtered" | "measured" | "none")
    vbat_use: str = "firmware-filtered"

    def to_dict(self) -> dict:
        return {"pwm_columns": list(self.pwm_columns), "vbat_column": self.vbat_column,
                "rows": self.rows, "rows_not_invertible": self.rows_not_invertible,
                "method": "inverse battery compensation + inverse legacy mixer",
                "vbat": self.vbat_use}


def pwm_columns(log: FlightLog) -> tuple[str, ...] | None:
    """The motor-output columns of ``log`` (``motor.m*`` preferred), or None."""
    for g in (FN.MOTOR, FN.PWM):
        if all(n in log for n in g):
            return tuple(g)
    return None


def vbat_series(log: FlightLog) -> tuple[str, np.ndarray, np.ndarray] | None:
    """(column, time [s], battery voltage [V]) or None if the log has no battery column."""
    if FN.VBAT in log:
        t, v = log.series(FN.VBAT)
        return FN.VBAT, t, v
    if FN.VBAT_MV in log:
        t, v = log.series(FN.VBAT_MV)
        return FN.VBAT_MV, t, frames.mv_to_v(v)
    return None


def firmware_vbat_filter(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The firmware's 1 kHz supply low-pass evaluated at the sample times ``t`` [s]."""
    out = np.empty_like(np.asarray(v, dtype=float))
    if out.size == 0:
        return out
    out[0] = v[0]
    keep = np.power(1.0 - VBAT_FILTER_ALPHA, np.diff(t) * VBAT_FILTER_RATE_HZ)
    for k in range(1, out.size):
        out[k] = v[k] + keep[k - 1] * (out[k - 1] - v[k])
    return out


def vmotor_to_thrust(vm: np.ndarray) -> np.ndarray:
    """Firmware cubic thrust(V_motor) [N per motor] (motors.c, 2.1+ propellers)."""
    c0, c1, c2, c3 = VMOTOR2THRUST
    return c0 + vm * (c1 + vm * (c2 + vm * c3))


def invert_battery_comp(pwm: np.ndarray, vbat_f: np.ndarray) -> np.ndarray:
    """Mixer command [motor units] that produced ``pwm`` at filtered voltage ``vbat_f`` [V];
    NaN where not invertible (PWM 0 or ≥ 65535, voltage below the compensation minimum)."""
    pwm = np.asarray(pwm, dtype=float)
    v = np.broadcast_to(np.asarray(vbat_f, dtype=float), pwm.shape)
    cmd = vmotor_to_thrust(pwm / UINT16_MAX * v) / THRUST_MAX_N * UINT16_MAX
    bad = (pwm <= 0) | (pwm >= UINT16_MAX) | (v < VBAT_MIN_COMP) | ~np.isfinite(pwm)
    return np.where(bad, np.nan, cmd)


def invert_mixer(m: np.ndarray) -> np.ndarray:
    """(N, 4) motor commands -> (N, 4) [thrust, roll, pitch, yaw] of the legacy mixer."""
    m = np.asarray(m, dtype=float)
    m1, m2, m3, m4 = m[:, 0], m[:, 1], m[:, 2], m[:, 3]
    return np.column_stack([(m1 + m2 + m3 + m4) / 4.0, (m3 + m4 - m1 - m2) / 2.0,
                            (m1 + m4 - m2 - m3) / 2.0, (m1 - m2 + m3 - m4) / 4.0])


def motor_commands(log: FlightLog, vbat_filtered: bool = True
                   ) -> tuple[np.ndarray, np.ndarray, MotorInputs]:
    """(time [s], (N, 4) per-motor mixer commands, info) at the rows where all PWM columns were
    sampled. LogFormatError if the log has no motor columns.

    ``vbat_filtered`` True: the command the firmware gave (its compensation inverted with its
    own ~100 ms low-passed voltage). False: the command-equivalent of the thrust the motors
    produced, PWM x the *measured* battery voltage (a loaded cell sags within milliseconds,
    faster than the firmware's filter follows, so on thrust changes the motors get less than
    commanded; the thrust map fits this one, see thrust_map.py)."""
    cols = pwm_columns(log)
    if cols is None:
        raise LogFormatError(
            f"{log.path or 'flight log'}: no command columns and no motor outputs; need "
            f"{', '.join(FN.CMD_RPY_INDI)} or {', '.join(FN.MOTOR)} or {', '.join(FN.PWM)}")
    X = np.column_stack([log[c] for c in cols])
    ok = np.all(np.isfinite(X), axis=1)
    t, P = log.time[ok], X[ok]
    if t.size < 2:
        raise LogFormatError(f"{log.path or 'flight log'}: motor columns have < 2 samples")
    warnings: list[str] = []
    vb = vbat_series(log)
    if vb is None:
        warnings.append("no battery-voltage column (pm.vbat / pm.vbatMV): the motor PWM is "
                        "used as the mixer command; battery compensation is not inverted")
        M = np.where((P <= 0) | (P >= UINT16_MAX), np.nan, P)
        vcol = None
    else:
        vcol, tv, v = vb
        if tv.size < 2:
            raise LogFormatError(f"{log.path or 'flight log'}: {vcol} has < 2 samples")
        if np.ptp(v) == 0.0:
            warnings.append(f"{vcol} is stuck at {v[0]:g} V for the whole log (faulty channel?): "
                            f"the battery compensation is inverted with that value, which is "
                            f"right only if the firmware compensated with it too")
        vi = np.interp(t, tv, v)
        vf = firmware_vbat_filter(t, vi) if vbat_filtered else vi
        M = invert_battery_comp(P, vf[:, None])
    bad = int(np.sum(~np.all(np.isfinite(M), axis=1)))
    use = "none" if vcol is None else ("firmware-filtered" if vbat_filtered else "measured")
    return t, M, MotorInputs(cols, vcol, int(t.size), bad, warnings, use)


def add_motor_commands(log: FlightLog, vbat_filtered: bool = True
                       ) -> tuple[FlightLog, MotorInputs]:
    """A copy of ``log`` with the reconstructed ``derived.cmd_*`` columns (NaN where the motors
    were not sampled or not invertible; such rows become gaps for the estimators);
    ``vbat_filtered`` as in :func:`motor_commands`."""
    t, M, info = motor_commands(log, vbat_filtered)
    C = invert_mixer(M)
    idx = np.searchsorted(log.time, t)
    cols = dict(log.columns)
    for k, name in enumerate((FN.DERIVED_THRUST,) + FN.DERIVED_RPY):
        v = np.full(log.time.shape, np.nan)
        v[idx] = C[:, k]
        cols[name] = v
    out = FlightLog(log.time, cols, log.meta, log.path, log.kind, log.truncated)
    return out, info
