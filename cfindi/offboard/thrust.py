"""Thrust mapping: collective thrust [N] -> legacy thrust command (the RPYT ``thrust`` field).

The thesis' mapping is T = K_cmd * T_cmd (§3.3.3). ``K_cmd`` comes from the identification output
(a TOML with ``K_cmd`` / ``k_cmd`` [N per command unit], or ``K_thr`` [m/s^2 per unit] times the
mass) or, by default, from the vehicle's motor map: with the firmware's battery compensation
each of the 4 motors gives cmd/65535 * THRUST_MAX, so K_cmd = 4 * THRUST_MAX / 65535.
Every ThrustMap carries the source of its number.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cfindi import frames
from cfindi.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

RPYT_MIN, RPYT_MAX = 1000, 60000  # fw crtp_commander_rpyt.c: < 1000 -> 0, capped at 60000


@dataclass(frozen=True)
class ThrustMap:
    """``k_cmd`` [N of collective thrust per command unit] and where it came from."""

    k_cmd: float
    source: str

    def __post_init__(self) -> None:
        if not (math.isfinite(self.k_cmd) and 1e-7 < self.k_cmd < 1e-3):
            raise ConfigError(f"K_cmd = {self.k_cmd!r} N/unit is not plausible for a Crazyflie "
                              f"(expected ~7e-6; source {self.source})")

    def to_cmd(self, thrust_n: float) -> int:
        """Collective thrust [N] -> RPYT thrust command (0 below the firmware's 1000, cap 60000)."""
        cmd = float(thrust_n) / self.k_cmd if math.isfinite(thrust_n) else 0.0
        if cmd < RPYT_MIN:
            return 0
        return int(min(cmd, RPYT_MAX))

    def to_newton(self, cmd: float) -> float:
        return float(cmd) * self.k_cmd


def default_thrust_map(vehicle_name: str = "cf21") -> ThrustMap:
    """From the vehicle parameters' motor map (THRUST_MAX per motor), via cfindi.frames."""
    from cfindi.params.vehicle import load_vehicle

    vp = load_vehicle(vehicle_name)
    if vp.motor_map is None:
        raise ConfigError(f"vehicle {vehicle_name!r} has no motor map: give a thrust map file")
    per_unit = float(frames.cmd_to_collective_thrust(1.0, vp.motor_map.cmd_thrust_max))
    return ThrustMap(per_unit, f"vehicle {vehicle_name}: 4 x THRUST_MAX "
                               f"{vp.motor_map.cmd_thrust_max} N / 65535 (battery-compensated)")


def _find(d: Any, keys: tuple[str, ...]) -> tuple[str, Any] | None:
    if isinstance(d, dict):
        for k, v in d.items():
            if k in keys:
                return k, v
        for k, v in d.items():
            if k == "ci95":  # half-widths, never the value
                continue
            hit = _find(v, keys)
            if hit:
                return hit
    return None


def load_thrust_map(path: str | Path, mass: float, vbat: float = 3.7) -> ThrustMap:
    """Read the identified ``K_cmd`` from a TOML (the identification output, any table), or,
    if the file has a ``[thrust_map]`` table (the chosen non-linear stand map), that map at
    battery voltage ``vbat`` [V] (cfindi.offboard.thrust_pwm.PwmThrustMap, same ``to_cmd``).

    ``K_cmd`` (or ``K_thr``) is the thesis' specific mapping [m/s^2 per motor unit] (eq 3.17,
    same unit as the firmware's K_thr = 2.473e-4); the collective thrust per unit is
    ``K_cmd * mass`` [N]. Values may be plain numbers or ``{value = ...}`` tables.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"cannot read thrust map {p}: {exc}") from exc
    if "thrust_map" in data:
        from cfindi.offboard.thrust_pwm import pwm_thrust_map

        return pwm_thrust_map(data["thrust_map"], p.name, vbat)  # type: ignore[return-value]
    hit = _find(data, ("K_cmd", "k_cmd", "K_thr", "k_thr"))
    if hit is None:
        raise ConfigError(f"{p}: no K_cmd (or K_thr) entry [m/s^2 per motor unit]")
    key, val = hit
    if isinstance(val, dict):
        val = val.get("value")
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not 1e-5 < float(val) < 1e-2:
        raise ConfigError(f"{p}: {key} = {val!r} is not a plausible m/s^2 per unit value (~2.5e-4)")
    if not (math.isfinite(mass) and mass > 0):
        raise ConfigError(f"vehicle mass must be > 0 to use {key}")
    return ThrustMap(float(val) * mass, f"{p.name}: {key} = {val} m/s^2/unit x mass {mass} kg")
