"""Static rotor maps: rotor speed <-> thrust/torque, and for vehicles with a ``motor_map`` (cf21)
the firmware command chain.

Two command quantities exist on a Crazyflie (firmware-indi.md 4.3):

* ``cmd`` -- the per-motor value the legacy mixer produces (0..65535, ``motor.m1req``-like
  before capping). With battery compensation the firmware makes each motor produce
  ``cmd/65535 * THRUST_MAX`` [N] (0 below THRUST_MIN, i.e. cmd < ~7000). :func:`cmd_to_thrust`.
* ``pwm`` -- the final PWM ratio 0..65535 (log ``motor.m1``), after compensation. The motor
  voltage is ``vbat*pwm/65535`` and thrust is Bitcraze's cubic in motor voltage
  (VMOTOR2THRUST0..3). :func:`pwm_to_thrust` / :func:`thrust_to_pwm`.

The cf21 plant uses the same cubic, so ``pwm = thrust_to_pwm(cmd_to_thrust(cmd), vbat)``
reproduces the firmware's compensation exactly and every motor produces cmd/65535*0.12 N.
Thrust <-> steady-state rotor speed is T = thrust_lin*W + thrust_quad*W^2 (vehicles.toml).
All functions are elementwise (any shape).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from cfindi.errors import ConfigError
from cfindi.params.vehicle import MotorMap, VehicleParams

CMD_MAX = 65535.0


def _mm(params: VehicleParams) -> MotorMap:
    if params.motor_map is None:
        raise ConfigError(f"vehicle {params.name!r} has no motor_map (no firmware command chain)")
    return params.motor_map


def rotor_speed_to_thrust(omega, params: VehicleParams) -> np.ndarray:
    """Per-rotor thrust [N] at rotor speed ``omega`` [rad/s]."""
    w = np.asarray(omega, dtype=float)
    return params.thrust_lin * w + params.thrust_quad * w * w


def rotor_speed_to_torque(omega, params: VehicleParams) -> np.ndarray:
    """Per-rotor drag torque magnitude [N m] at rotor speed ``omega`` [rad/s]."""
    w = np.asarray(omega, dtype=float)
    return params.torque_lin * w + params.torque_quad * w * w


def thrust_to_rotor_speed(thrust, params: VehicleParams) -> np.ndarray:
    """Steady-state rotor speed [rad/s] producing per-rotor ``thrust`` [N] (>= 0, clipped at 0)."""
    t = np.maximum(np.asarray(thrust, dtype=float), 0.0)
    a, b = params.thrust_quad, params.thrust_lin
    if a == 0.0:
        return t / b
    return (-b + np.sqrt(b * b + 4.0 * a * t)) / (2.0 * a)


def cmd_to_thrust(cmd, params: VehicleParams) -> np.ndarray:
    """Per-motor thrust [N] of the battery-compensated firmware command ``cmd`` (0..65535)."""
    mm = _mm(params)
    c = np.clip(np.asarray(cmd, dtype=float), 0.0, CMD_MAX)
    f = c / CMD_MAX * mm.cmd_thrust_max
    return np.where(f < mm.cmd_thrust_min, 0.0, f)


def thrust_to_cmd(thrust, params: VehicleParams) -> np.ndarray:
    """Inverse of :func:`cmd_to_thrust` on its linear range (float command, clipped 0..65535)."""
    mm = _mm(params)
    return np.clip(np.asarray(thrust, dtype=float) / mm.cmd_thrust_max * CMD_MAX, 0.0, CMD_MAX)


def cmd_to_rotor_speed(cmd, params: VehicleParams) -> np.ndarray:
    """Steady-state rotor speed [rad/s] for the compensated firmware command (plant input)."""
    return thrust_to_rotor_speed(cmd_to_thrust(cmd, params), params)


def rotor_speed_to_cmd(omega, params: VehicleParams) -> np.ndarray:
    """Compensated firmware command whose steady state is rotor speed ``omega``."""
    return thrust_to_cmd(rotor_speed_to_thrust(omega, params), params)


def vmotor_to_thrust(vmotor, params: VehicleParams) -> np.ndarray:
    """Per-motor thrust [N] at motor voltage ``vmotor`` [V] (Bitcraze cubic, >= 0)."""
    c0, c1, c2, c3 = _mm(params).vmotor2thrust
    v = np.asarray(vmotor, dtype=float)
    return np.maximum(c0 + v * (c1 + v * (c2 + v * c3)), 0.0)


def thrust_to_vmotor(thrust, params: VehicleParams) -> np.ndarray:
    """Motor voltage [V] producing ``thrust`` [N]: real root of the cubic (the firmware's
    Cardano inversion), 0 where thrust <= 0."""
    c0, c1, c2, c3 = _mm(params).vmotor2thrust
    t = np.asarray(thrust, dtype=float)
    if c3 == 0.0:  # a quadratic (or linear) map, e.g. the heavy preset: its positive root
        if c2 == 0.0:
            return np.where(t > 0.0, (t - c0) / c1, 0.0)
        disc = np.sqrt(np.maximum(c1 * c1 - 4.0 * c2 * (c0 - t), 0.0))
        return np.where(t > 0.0, (-c1 + disc) / (2.0 * c2), 0.0)
    p = -c2 / (3.0 * c3)
    q = p ** 3 + (c2 * c1 - 3.0 * c3 * (c0 - t)) / (6.0 * c3 * c3)
    r = c1 / (3.0 * c3)
    qrp = np.sqrt(q * q + (r - p * p) ** 3)
    v = np.cbrt(q + qrp) + np.cbrt(q - qrp) + p
    return np.where(t > 0.0, v, 0.0)


def _vbat(vbat, params: VehicleParams):
    v = _mm(params).vbat_nominal if vbat is None else np.asarray(vbat, dtype=float)
    if np.any(np.asarray(v) <= 0.0):
        raise ConfigError(f"battery voltage must be > 0, got {vbat}")
    return v


def pwm_to_thrust(pwm, params: VehicleParams, vbat=None) -> np.ndarray:
    """Per-motor thrust [N] at PWM ratio ``pwm`` (0..65535, log ``motor.m1``) and battery
    voltage ``vbat`` [V] (default: the vehicle's nominal voltage)."""
    v = _vbat(vbat, params)
    return vmotor_to_thrust(np.clip(np.asarray(pwm, float), 0.0, CMD_MAX) / CMD_MAX * v, params)


def thrust_to_pwm(thrust, params: VehicleParams, vbat=None) -> np.ndarray:
    """PWM ratio (float, clipped 0..65535) that produces ``thrust`` [N] at ``vbat`` [V]."""
    v = _vbat(vbat, params)
    return np.clip(thrust_to_vmotor(thrust, params) / v * CMD_MAX, 0.0, CMD_MAX)


@njit(cache=True, fastmath=False, nogil=True)
def pwm_to_rotor_speed_kernel(pwm, vbat, c, kf, out):
    """pwm (n, m) PWM ratios -> out (n, m) steady-state rotor speeds [rad/s] (the simulator's
    per-tick conversion of firmware-form controller outputs; row i uses kf row i or 0).

    vbat [V]; c (4,) VMOTOR2THRUST0..3; kf (1|n, 2) = (thrust_lin, thrust_quad) per vehicle.
    Same maps as :func:`pwm_to_thrust` followed by :func:`thrust_to_rotor_speed`.
    """
    nk = 1 if kf.shape[0] > 1 else 0
    for i in range(pwm.shape[0]):
        b = kf[i * nk, 0]
        a = kf[i * nk, 1]
        for j in range(pwm.shape[1]):
            v = min(max(pwm[i, j], 0.0), CMD_MAX) / CMD_MAX * vbat
            t = max(c[0] + v * (c[1] + v * (c[2] + v * c[3])), 0.0)
            if a == 0.0:
                out[i, j] = t / b
            else:
                out[i, j] = (-b + np.sqrt(b * b + 4.0 * a * t)) / (2.0 * a)


def pwm_to_rotor_speed(pwm, params: VehicleParams, vbat=None) -> np.ndarray:
    """Steady-state rotor speed [rad/s] at PWM ratio ``pwm`` (any shape) and battery voltage ``vbat``."""
    v = float(_vbat(vbat, params))
    p = np.asarray(pwm, dtype=float)
    shape = p.shape
    flat = np.ascontiguousarray(p.reshape(-1, 1))
    out = np.empty_like(flat)
    pwm_to_rotor_speed_kernel(flat, v, np.asarray(_mm(params).vmotor2thrust, dtype=float),
                              np.array([[params.thrust_lin, params.thrust_quad]]), out)
    return out.reshape(shape)


def rotor_speed_to_pwm(omega, params: VehicleParams, vbat=None) -> np.ndarray:
    """PWM ratio whose steady state is rotor speed ``omega`` [rad/s] at ``vbat``."""
    return thrust_to_pwm(rotor_speed_to_thrust(omega, params), params, vbat)


def battery_compensate(cmd, params: VehicleParams, vbat=None) -> np.ndarray:
    """The firmware's battery compensation: mixer command -> PWM ratio (float; 0 below THRUST_MIN).

    Same result as ``motors.c`` (THRUST_MAX scaling, THRUST_MIN cut-off, cubic inversion).
    """
    f = cmd_to_thrust(cmd, params)
    return np.where(f > 0.0, thrust_to_pwm(f, params, vbat), 0.0)


def first_order_alpha(tau: float, dt: float) -> float:
    """ZOH-discretised first-order lag coefficient alpha = 1 - exp(-dt/tau) (thesis eq 3.4)."""
    if not (tau > 0.0 and dt > 0.0):
        raise ConfigError(f"tau and dt must be > 0 (got {tau}, {dt})")
    return float(1.0 - np.exp(-dt / tau))
