"""True firmware-unit values of a mock vehicle (tests only: the tune never reads them).

The mock's chain per motor: command c -> the firmware's battery compensation (its own cubic,
cfindi.fw.power) -> PWM -> the VEHICLE's thrust map (vehicles.toml ``motor_map``). For a vehicle
whose thrust map differs from the firmware's (the heavy preset) the thrust per command unit at
hover is the local slope dT/dc of that chain, found here by central differences.
"""
from __future__ import annotations

import numpy as np

from cfindi.dynamics.actuators import pwm_to_thrust
from cfindi.fw import ident_names as FN
from cfindi.fw.power import battery_comp_kernel
from cfindi.params.vehicle import VehicleParams


def chain_thrust(c: float, vp: VehicleParams, vbat: float) -> float:
    """Per-motor thrust [N] of mixer command ``c`` at battery voltage ``vbat`` [V]."""
    return float(pwm_to_thrust(battery_comp_kernel(float(c), vbat), vp, vbat))


def truth(vp: VehicleParams, vbat: float = 3.9) -> dict[str, float]:
    """g1_p/q/r, G2 (SI and firmware), tau, K_cmd and the hover command of ``vp``."""
    w = vp.mass * vp.gravity / 4.0
    lo, hi = 1000.0, 60000.0
    for _ in range(60):  # hover command by bisection on the chain
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if chain_thrust(mid, vp, vbat) < w else (lo, mid)
    c0 = 0.5 * (lo + hi)
    k = (chain_thrust(c0 + 500, vp, vbat) - chain_thrust(c0 - 500, vp, vbat)) / 1000.0
    iinv = np.linalg.inv(vp.inertia_matrix)
    w0 = vp.hover_rotor_speed()
    dT_dw = vp.thrust_lin + 2.0 * vp.thrust_quad * w0
    dQ_dw = vp.torque_lin + 2.0 * vp.torque_quad * w0
    dw_dc = k / dT_dw
    g2 = iinv[2, 2] * 4.0 * vp.rotor_inertia * dw_dc
    return {FN.G1[0]: float(iinv[0, 0] * 2.0 * vp.lever_y * k),
            FN.G1[1]: float(iinv[1, 1] * 2.0 * vp.lever_x * k),
            FN.G1[2]: float(iinv[2, 2] * 4.0 * dQ_dw * dw_dc),
            "G2_si": float(g2), FN.G2: float(g2 * 500.0), "tau": float(vp.motor_tau),
            "K_cmd": float(4.0 * k / vp.mass), "hover_cmd": float(c0)}
