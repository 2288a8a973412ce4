"""Non-linear thrust map for the offboard loop: a thrust-stand map in PWM and battery voltage.

``cfindi estimate thrust-map STAND.csv --params-out F`` writes the chosen model as a
``[thrust_map]`` table (cfindi.ident.thrust_models: total thrust T [N] of the four rotors at a
common PWM p, x = p/65535: ``linear`` k·x, ``quadratic`` a·x + b·x², ``voltage``
(a + c·V)·x + (b + d·V)·x²). It is information for the ground station, not a firmware
parameter (never uploaded). The offboard loop sends a legacy thrust *command*, which the firmware
battery-compensates into PWM (cfindi.fw.power); so a thrust [N] becomes a command in two steps:

1. the PWM the map needs for T at the battery voltage V: p = map⁻¹(T, V);
2. the command whose battery compensation at V gives p (cfindi.ident.motors.invert_battery_comp:
   firmware cubic f(p/65535·V) as a fraction of THRUST_MAX).

V [V] is the measured battery voltage: given per call, else the one the map was made for
(:meth:`PwmThrustMap.at_vbat`; the offboard loop has no battery telemetry yet).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from cfindi.errors import ConfigError
from cfindi.offboard.thrust import RPYT_MAX, RPYT_MIN

PWM_MAX = 65535.0
_NCOEF = {"linear": 1, "quadratic": 2, "voltage": 4}


@dataclass(frozen=True)
class PwmThrustMap:
    """Stand map ``model`` with ``coef`` (T [N] total), battery voltage ``vbat`` [V], source."""

    model: str
    coef: tuple[float, ...]
    vbat: float
    source: str

    def __post_init__(self) -> None:
        if self.model not in _NCOEF or len(self.coef) != _NCOEF[self.model]:
            raise ConfigError(f"thrust map {self.source}: model {self.model!r} with "
                              f"{len(self.coef)} coefficients (expected one of "
                              f"{', '.join(f'{k} ({n})' for k, n in _NCOEF.items())})")
        if not (math.isfinite(self.vbat) and 2.5 <= self.vbat <= 4.5):
            raise ConfigError(f"thrust map {self.source}: battery voltage {self.vbat!r} V is "
                              f"not a 1S LiPo voltage (2.5-4.5 V)")
        if not all(math.isfinite(c) for c in self.coef) or not self.thrust(PWM_MAX) > 0:
            raise ConfigError(f"thrust map {self.source}: coefficients {self.coef} give no "
                              f"positive thrust at full PWM")

    def at_vbat(self, vbat: float) -> "PwmThrustMap":
        """The same map at measured battery voltage ``vbat`` [V]."""
        return replace(self, vbat=float(vbat))

    def _ab(self, vbat: float) -> tuple[float, float]:
        c = self.coef
        if self.model == "linear":
            return c[0], 0.0
        if self.model == "quadratic":
            return c[0], c[1]
        return c[0] + c[2] * vbat, c[1] + c[3] * vbat

    def thrust(self, pwm: float, vbat: float | None = None) -> float:
        """Total thrust [N] at PWM ``pwm`` (0..65535) and ``vbat`` [V] (default: the map's)."""
        a, b = self._ab(self.vbat if vbat is None else vbat)
        x = float(pwm) / PWM_MAX
        return a * x + b * x * x

    def pwm_for(self, thrust_n: float, vbat: float | None = None) -> float:
        """PWM (float, may exceed 65535 if unreachable) giving ``thrust_n`` [N] at ``vbat``."""
        a, b = self._ab(self.vbat if vbat is None else vbat)
        t = max(float(thrust_n), 0.0)
        if b == 0.0:
            x = t / a
        else:
            disc = a * a + 4.0 * b * t
            x = (-a + math.sqrt(disc)) / (2.0 * b) if disc >= 0 else math.inf
        return x * PWM_MAX

    def to_cmd(self, thrust_n: float, vbat: float | None = None) -> int:
        """Collective thrust [N] -> RPYT thrust command at battery ``vbat`` [V] (0 below the
        firmware's 1000, cap 60000; a thrust the motors cannot give at ``vbat`` -> the cap)."""
        if not math.isfinite(thrust_n) or thrust_n <= 0:
            return 0
        from cfindi.ident.motors import invert_battery_comp

        v = self.vbat if vbat is None else float(vbat)
        p = self.pwm_for(thrust_n, v)
        if not p < PWM_MAX:
            return RPYT_MAX
        cmd = float(invert_battery_comp(np.array([p]), np.array([v]))[0])
        if not math.isfinite(cmd) or cmd < RPYT_MIN:
            return 0
        return int(min(cmd, RPYT_MAX))


def pwm_thrust_map(table: Any, source: str, vbat: float = 3.7) -> PwmThrustMap:
    """A ``[thrust_map]`` table (model, coef) -> PwmThrustMap at ``vbat`` [V]; ConfigError if
    malformed."""
    if not isinstance(table, dict) or "model" not in table or "coef" not in table:
        raise ConfigError(f"{source}: [thrust_map] needs 'model' and 'coef'")
    coef = table["coef"]
    if not isinstance(coef, list) or not all(
            isinstance(c, (int, float)) and not isinstance(c, bool) for c in coef):
        raise ConfigError(f"{source}: [thrust_map] coef must be a list of numbers, got {coef!r}")
    return PwmThrustMap(str(table["model"]), tuple(float(c) for c in coef), float(vbat),
                        f"{source}: [thrust_map] {table['model']} "
                        f"({table.get('criterion', 'chosen map')})")
