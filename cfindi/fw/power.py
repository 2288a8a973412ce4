"""The firmware's output chain per 1 kHz step: legacy mixer -> battery compensation -> cap.

(``power_distribution_quadrotor.c``, ``motors.c``, ``stabilizer.c``; firmware-indi.md 4.2-4.3.)

* Legacy mixer: r = (int16)(roll/2), p = (int16)(pitch/2) (truncation toward zero),
  m1 = T − r + p + y, m2 = T − r − p − y, m3 = T + r − p + y, m4 = T + r + p − y, evaluated in
  float and stored as int32 (truncation). roll/pitch/yaw are the int16 ``control_t`` fields.
* Battery compensation (2.1+ props): f = c/65535·THRUST_MAX; f < THRUST_MIN (c < 7000) -> 0;
  else V_motor = Cardano root of the cubic thrust(V), PWM = 65535·V_motor/V_bat (int32); V_bat
  below 2 V -> 0. V_bat is the supply voltage low-passed per step, V ← V + 0.01 (V_bat − V).
* Cap: if the largest motor exceeds 65535 the excess is subtracted from all (keeps the
  differential); then each is floored at idleThrust (0) -> uint16 ``motor.m1..m4``.

Numba kernels (``*_kernel``) work on scalars/length-4 arrays; numpy wrappers below are batched.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from cfindi.fw.names import (
    IDLE_THRUST, THRUST_MAX_N, THRUST_MIN_N, UINT16_MAX, VBAT_FILTER_ALPHA, VBAT_MIN_COMP,
    VMOTOR2THRUST,
)

_J = dict(cache=True, fastmath=False, error_model="numpy")
_C0, _C1, _C2, _C3 = VMOTOR2THRUST
_P = -_C2 / (3.0 * _C3)
_R = _C1 / (3.0 * _C3)


@nb.njit(**_J, inline="always")
def trunc_int16(x: float) -> float:
    """C float -> int16_t conversion: truncation toward zero, saturated (value kept as float);
    NaN -> 0 as the Cortex-M4's VCVT gives it."""
    if x != x:
        return 0.0
    if x >= 32767.0 or x <= -32768.0:  # before math.trunc (int64 in numba: inf would wrap)
        return 32767.0 if x > 0.0 else -32768.0
    return float(math.trunc(x))


@nb.njit(**_J, inline="always")
def to_int32(x: float) -> float:
    """C float -> int32_t on the Cortex-M4 (VCVT): truncation toward zero, saturated, NaN -> 0."""
    if x != x:
        return 0.0
    if x >= 2147483647.0 or x <= -2147483648.0:
        return 2147483647.0 if x > 0.0 else -2147483648.0
    return float(math.trunc(x))


@nb.njit(**_J)
def mix_legacy_kernel(thrust: float, roll: float, pitch: float, yaw: float, out: np.ndarray) -> None:
    """Legacy mixer; roll/pitch/yaw are int16 values (as floats); out (4,) int32 values as floats."""
    r = math.trunc(roll / 2.0)
    p = math.trunc(pitch / 2.0)
    out[0] = to_int32(thrust - r + p + yaw)
    out[1] = to_int32(thrust - r - p - yaw)
    out[2] = to_int32(thrust + r - p + yaw)
    out[3] = to_int32(thrust + r + p - yaw)


@nb.njit(**_J)
def battery_comp_kernel(cmd: float, vbat: float) -> float:
    """motorsCompensateBatteryVoltage (2.1+ props): mixer command -> PWM ratio (int32 value)."""
    if vbat < VBAT_MIN_COMP:
        return 0.0
    f = cmd / UINT16_MAX * THRUST_MAX_N
    if f < THRUST_MIN_N:
        return 0.0
    q = _P * _P * _P + (_C2 * _C1 - 3.0 * _C3 * (_C0 - f)) / (6.0 * _C3 * _C3)
    rp = _R - _P * _P
    qrp = math.sqrt(q * q + rp * rp * rp)
    v_motor = np.cbrt(q + qrp) + np.cbrt(q - qrp) + _P
    return math.trunc(UINT16_MAX * v_motor / vbat)


@nb.njit(**_J)
def cap_kernel(req: np.ndarray, out: np.ndarray) -> None:
    """powerDistributionCap: common-mode reduction to ≤ 65535, floor at idle -> out (uint16 values)."""
    hi = 0.0
    for i in range(4):
        if req[i] > hi:
            hi = req[i]
    red = hi - UINT16_MAX if hi > UINT16_MAX else 0.0
    for i in range(4):
        v = req[i] - red
        out[i] = IDLE_THRUST if v < IDLE_THRUST else v


@nb.njit(**_J)
def power_step_kernel(thrust: float, roll: float, pitch: float, yaw: float, vbat_f: float,
                      req: np.ndarray, pwm: np.ndarray) -> None:
    """Mixer + battery compensation + cap; ``req`` <- ``motor.m*req``, ``pwm`` <- ``motor.m*``."""
    mix_legacy_kernel(thrust, roll, pitch, yaw, req)
    for i in range(4):
        req[i] = battery_comp_kernel(req[i], vbat_f)
    cap_kernel(req, pwm)


@nb.njit(**_J, inline="always")
def vbat_filter(vbat_f: float, vbat: float) -> float:
    """Supply-voltage low-pass of stabilizer.c, one 1 kHz step."""
    return vbat_f + VBAT_FILTER_ALPHA * (vbat - vbat_f)


# ------------------------------------------------------------------ numpy wrappers ---------
def to_int16(x: np.ndarray | float) -> np.ndarray:
    """float -> int16 as C does it (truncation toward zero, saturated)."""
    return np.clip(np.trunc(np.asarray(x, dtype=float)), -32768, 32767).astype(np.int16)


def mix_legacy(thrust, roll, pitch, yaw) -> np.ndarray:
    """(..., 4) int32 motor commands of the legacy mixer (roll/pitch/yaw truncated to int16 first)."""
    t = np.asarray(thrust, dtype=float)
    r = np.trunc(to_int16(roll).astype(float) / 2.0)
    p = np.trunc(to_int16(pitch).astype(float) / 2.0)
    y = to_int16(yaw).astype(float)
    m = np.stack(np.broadcast_arrays(t - r + p + y, t - r - p - y, t + r - p + y, t + r + p - y),
                 axis=-1)
    return np.trunc(m).astype(np.int32)


def battery_compensate(cmd, vbat) -> np.ndarray:
    """Elementwise battery compensation: command -> PWM ratio (int32; may exceed 65535)."""
    c = np.asarray(cmd, dtype=float)
    v = np.broadcast_to(np.asarray(vbat, dtype=float), c.shape)
    out = np.empty(c.shape)
    for idx in np.ndindex(c.shape):
        out[idx] = battery_comp_kernel(float(c[idx]), float(v[idx]))
    return out.astype(np.int32)


def cap(req) -> np.ndarray:
    """(..., 4) int32 -> uint16 after the common-mode cap at 65535 and the idle floor."""
    r = np.asarray(req, dtype=np.int64)
    hi = np.max(r, axis=-1, keepdims=True)
    red = np.where(hi > UINT16_MAX, hi - UINT16_MAX, 0)
    return np.maximum(r - red, IDLE_THRUST).astype(np.uint16)


def power_chain(thrust, roll, pitch, yaw, vbat) -> tuple[np.ndarray, np.ndarray]:
    """(motor.m*req int32, motor.m* uint16) for control outputs and a filtered supply voltage."""
    req = battery_compensate(mix_legacy(thrust, roll, pitch, yaw),
                             np.asarray(vbat, dtype=float)[..., None])
    return req, cap(req)


def pwm_to_duty_8bit(pwm) -> np.ndarray:
    """Brushed-motor timer duty actually applied: (ratio >> 8)/256 (motorsConv16ToBits)."""
    return (np.asarray(pwm).astype(np.int64) >> 8) / 256.0
