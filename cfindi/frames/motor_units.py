"""Motor-level log units of the boundary module :mod:`cfindi.frames` (which re-exports them):
battery millivolts, RPM-deck rotor speeds, thrust-stand grams-force."""
from __future__ import annotations

import numpy as np


def mv_to_v(mv):
    """Millivolts (``pm.vbatMV``) -> volts."""
    return np.asarray(mv, dtype=float) * 1e-3


def rpm_to_rad_s(rpm):
    """Rotor speed [rpm] (RPM deck ``rpm.m*``) -> [rad/s]."""
    return np.asarray(rpm, dtype=float) * (2.0 * np.pi / 60.0)


def grams_force_to_newton(g_f, g: float = 9.81):
    """Load-cell grams-force -> newtons (thrust-stand ``weight[g]``)."""
    return np.asarray(g_f, dtype=float) * 1e-3 * g


def rad_s_to_rpm(w):
    """Rotor speed [rad/s] -> [rpm] (RPM deck units)."""
    return np.asarray(w, dtype=float) * (60.0 / (2.0 * np.pi))
