"""Vehicle parameter dataclasses and the TOML loader (``data/vehicles.toml``).

Every number in the data file is an inline table ``{value, unit, source}``; the loader checks that
each required field is present, finite and in range, and raises :class:`cfindi.errors.ConfigError`
with the vehicle and field name otherwise. SI units throughout (body FRD, world NED).
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from cfindi.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised only on 3.10
    import tomli as tomllib

#: Spin direction of each rotor as the sign of its angular velocity along body +z (FRD, down):
#: M1/M3 counter-clockwise seen from above = -z, M2/M4 clockwise = +z (docs/ARCHITECTURE.md).
ROTOR_SPIN_Z: tuple[float, float, float, float] = (-1.0, 1.0, -1.0, 1.0)
#: Signs of the rotor positions (x forward, y right): M1 FR, M2 RR, M3 RL, M4 FL.
ROTOR_X_SIGN: tuple[float, float, float, float] = (1.0, -1.0, -1.0, 1.0)
ROTOR_Y_SIGN: tuple[float, float, float, float] = (1.0, 1.0, -1.0, -1.0)


@dataclass(frozen=True)
class MotorMap:
    """Firmware motor-command chain of a vehicle (battery-compensated command and PWM)."""

    cmd_thrust_max: float          #: [N] per-motor thrust at command 65535 (THRUST_MAX)
    cmd_thrust_min: float          #: [N] below this the compensated output is 0 (THRUST_MIN)
    vmotor2thrust: tuple[float, float, float, float]  #: thrust [N] = c0 + c1 V + c2 V^2 + c3 V^3
    vbat_nominal: float            #: [V] battery voltage used when none is given


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of one quadrotor (SI, FRD body). See ``data/vehicles.toml`` for sources."""

    name: str
    description: str
    mass: float                    #: [kg]
    gravity: float                 #: [m/s^2]
    inertia: tuple[tuple[float, float, float], ...]  #: [kg m^2] 3x3, body FRD about the CG
    lever_x: float                 #: [m] |x| of each rotor
    lever_y: float                 #: [m] |y| of each rotor
    thrust_lin: float              #: [N/(rad/s)]
    thrust_quad: float             #: [N/(rad/s)^2]
    torque_lin: float              #: [N m/(rad/s)]
    torque_quad: float             #: [N m/(rad/s)^2]
    rotor_inertia: float           #: [kg m^2] I_rzz of one rotor (motor + propeller)
    motor_tau: float               #: [s] first-order rotor-speed lag
    omega_min: float               #: [rad/s] lowest commandable rotor speed
    omega_max: float               #: [rad/s] highest commandable rotor speed
    drag_lin: tuple[float, float, float]     #: [kg/s] body-frame linear drag (eq 3.2)
    drag_rotor: tuple[float, float, float]   #: [kg/rad] drag per unit of sum of rotor speeds
    motor_map: MotorMap | None = None
    rotor_gyro: bool = True        #: include rotor gyroscopic + spin-up reaction moments (eq 2.18)
    #: thrust factor of each motor M1..M4 at equal PWM (1 = nominal; the mock's weak-motor preset)
    motor_scale: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    sources: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)

    # ----- derived quantities -----------------------------------------------------------------
    @property
    def inertia_matrix(self) -> np.ndarray:
        """Inertia tensor as a (3, 3) array [kg m^2]."""
        return np.array(self.inertia, dtype=float)

    @property
    def rotor_positions(self) -> np.ndarray:
        """(4, 3) rotor positions in FRD [m] (z = 0), rows M1..M4."""
        return np.array([[sx * self.lever_x, sy * self.lever_y, 0.0]
                         for sx, sy in zip(ROTOR_X_SIGN, ROTOR_Y_SIGN)])

    @property
    def spin_z(self) -> np.ndarray:
        """(4,) sign of each rotor's spin along body +z."""
        return np.array(ROTOR_SPIN_Z)

    def rotor_thrust(self, omega: np.ndarray | float) -> np.ndarray:
        """Per-rotor thrust [N] at rotor speed ``omega`` [rad/s]."""
        w = np.asarray(omega, dtype=float)
        return self.thrust_lin * w + self.thrust_quad * w * w

    def hover_rotor_speed(self, extra_mass: float = 0.0) -> float:
        """Rotor speed [rad/s] at which four rotors carry (mass + extra_mass)*g."""
        t = (self.mass + extra_mass) * self.gravity / 4.0
        a, b = self.thrust_quad, self.thrust_lin
        if a == 0.0:
            return t / b
        return (-b + math.sqrt(b * b + 4.0 * a * t)) / (2.0 * a)

    def max_thrust(self) -> float:
        """Total thrust [N] of four rotors at ``omega_max``."""
        return 4.0 * float(self.rotor_thrust(self.omega_max))

    def with_(self, **changes: Any) -> "VehicleParams":
        """Copy with fields replaced (e.g. ``p.with_(mass=0.03, rotor_gyro=False)``), validated."""
        new = replace(self, **changes)
        _validate(new)
        return new


_REQUIRED_SCALARS = ("mass", "gravity", "lever_x", "lever_y", "thrust_lin", "thrust_quad",
                     "torque_lin", "torque_quad", "rotor_inertia", "motor_tau", "omega_min",
                     "omega_max")
_STRICTLY_POSITIVE = ("mass", "gravity", "lever_x", "lever_y", "motor_tau", "omega_max")
_OPTIONAL_KEYS = ("description", "motor_map", "rotor_gyro", "motor_scale")


def _num(vname: str, key: str, entry: Any) -> tuple[Any, str]:
    if isinstance(entry, Mapping):
        if "value" not in entry:
            raise ConfigError(f"vehicle {vname!r}: field {key!r} has no 'value'")
        if not str(entry.get("source", "")).strip():
            raise ConfigError(f"vehicle {vname!r}: field {key!r} has no 'source'")
        return entry["value"], str(entry["source"])
    return entry, ""  # plain numbers are accepted from user dicts (no source)


def _scalar(vname: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"vehicle {vname!r}: field {key!r} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"vehicle {vname!r}: field {key!r} is not finite ({value!r})")
    if v < 0.0:
        raise ConfigError(f"vehicle {vname!r}: field {key!r} must be >= 0, got {v}")
    return v


def _vector(vname: str, key: str, value: Any, n: int, signed: bool = False) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ConfigError(f"vehicle {vname!r}: field {key!r} must be a list of {n} numbers")
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise ConfigError(f"vehicle {vname!r}: field {key!r}[{i}] is not a finite number ({v!r})")
        if not signed and float(v) < 0.0:
            raise ConfigError(f"vehicle {vname!r}: field {key!r}[{i}] must be >= 0, got {v}")
        out.append(float(v))
    return tuple(out)


def _validate(p: VehicleParams) -> None:
    """Physical consistency checks on a constructed parameter set."""
    n = p.name
    for key in _REQUIRED_SCALARS:
        _scalar(n, key, getattr(p, key))
    for key in _STRICTLY_POSITIVE:
        if getattr(p, key) <= 0.0:
            raise ConfigError(f"vehicle {n!r}: field {key!r} must be > 0, got {getattr(p, key)}")
    if p.thrust_lin == 0.0 and p.thrust_quad == 0.0:
        raise ConfigError(f"vehicle {n!r}: thrust_lin and thrust_quad are both 0 (no thrust)")
    if p.omega_min >= p.omega_max:
        raise ConfigError(f"vehicle {n!r}: omega_min ({p.omega_min}) must be < omega_max ({p.omega_max})")
    inertia = np.array(p.inertia, dtype=float)
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise ConfigError(f"vehicle {n!r}: inertia must be a finite 3x3 matrix")
    if not np.allclose(inertia, inertia.T, rtol=1e-9, atol=1e-15):
        raise ConfigError(f"vehicle {n!r}: inertia must be symmetric")
    eig = np.linalg.eigvalsh(inertia)
    if eig[0] <= 0.0:
        raise ConfigError(f"vehicle {n!r}: inertia must be positive definite (eigenvalues {eig})")
    if eig[2] > eig[0] + eig[1] + 1e-15:
        raise ConfigError(f"vehicle {n!r}: inertia violates the triangle inequality")
    if p.max_thrust() <= p.mass * p.gravity:
        raise ConfigError(f"vehicle {n!r}: max thrust {p.max_thrust():.4f} N cannot lift "
                          f"{p.mass * p.gravity:.4f} N")


def vehicle_from_table(name: str, table: Mapping[str, Any]) -> VehicleParams:
    """Build and validate a :class:`VehicleParams` from one TOML table (``{value, unit, source}``)."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"vehicle {name!r}: expected a table, got {type(table).__name__}")
    known = set(_REQUIRED_SCALARS) | {"inertia", "drag_lin", "drag_rotor"} | set(_OPTIONAL_KEYS)
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(f"vehicle {name!r}: unknown field(s) {unknown}")
    sources: dict[str, str] = {}
    kw: dict[str, Any] = {}
    for key in (*_REQUIRED_SCALARS, "inertia", "drag_lin", "drag_rotor"):
        if key not in table:
            raise ConfigError(f"vehicle {name!r}: missing field {key!r}")
        value, sources[key] = _num(name, key, table[key])
        if key == "inertia":
            if not isinstance(value, (list, tuple)) or len(value) != 3:
                raise ConfigError(f"vehicle {name!r}: field 'inertia' must be a 3x3 list")
            kw[key] = tuple(_vector(name, f"inertia[{i}]", row, 3, signed=True)
                            for i, row in enumerate(value))
        elif key in ("drag_lin", "drag_rotor"):
            kw[key] = _vector(name, key, value, 3)
        else:
            kw[key] = _scalar(name, key, value)
    mm = table.get("motor_map")
    motor_map = None
    if mm is not None:
        if not isinstance(mm, Mapping):
            raise ConfigError(f"vehicle {name!r}: motor_map must be a table")
        mkw: dict[str, Any] = {}
        for key in ("cmd_thrust_max", "cmd_thrust_min", "vmotor2thrust", "vbat_nominal"):
            if key not in mm:
                raise ConfigError(f"vehicle {name!r}: motor_map is missing field {key!r}")
            value, sources[f"motor_map.{key}"] = _num(name, f"motor_map.{key}", mm[key])
            mkw[key] = (_vector(name, key, value, 4, signed=True) if key == "vmotor2thrust"
                        else _scalar(name, f"motor_map.{key}", value))
        if mkw["cmd_thrust_max"] <= mkw["cmd_thrust_min"] or mkw["vbat_nominal"] <= 0.0:
            raise ConfigError(f"vehicle {name!r}: motor_map needs 0 <= cmd_thrust_min < "
                              f"cmd_thrust_max and vbat_nominal > 0")
        motor_map = MotorMap(**mkw)
    scale = (1.0, 1.0, 1.0, 1.0)
    if "motor_scale" in table:
        value, sources["motor_scale"] = _num(name, "motor_scale", table["motor_scale"])
        scale = _vector(name, "motor_scale", value, 4)
        if not all(0.3 <= x <= 1.5 for x in scale):
            raise ConfigError(f"vehicle {name!r}: motor_scale must be within 0.3..1.5, got {scale}")
    gyro = table.get("rotor_gyro", True)
    if not isinstance(gyro, bool):
        raise ConfigError(f"vehicle {name!r}: rotor_gyro must be true/false")
    p = VehicleParams(name=name, description=str(table.get("description", "")),
                      motor_map=motor_map, rotor_gyro=gyro, motor_scale=scale,
                      sources=sources, **kw)
    _validate(p)
    return p


def _read_toml(path: Path | None) -> dict[str, Any]:
    try:
        if path is None:
            text = resources.files("cfindi.params").joinpath("data/vehicles.toml").read_text("utf-8")
        else:
            text = Path(path).read_text(encoding="utf-8")
        return tomllib.loads(text)
    except OSError as exc:
        raise ConfigError(f"cannot read vehicle file {path}: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"vehicle file {path or 'vehicles.toml'} is not valid TOML: {exc}") from exc


def available_vehicles(path: str | Path | None = None) -> list[str]:
    """Names of the vehicles defined in the (default or given) TOML file."""
    return sorted(_read_toml(Path(path) if path else None))


def load_vehicle(name: str, path: str | Path | None = None) -> VehicleParams:
    """Load vehicle ``name`` from ``data/vehicles.toml`` (or ``path``); raises ConfigError.

    ``name`` may also be a ``FILE.toml`` (same format) holding one vehicle table (its name
    is the table's), or ``FILE.toml:NAME`` for one of several."""
    if path is None and (name.endswith(".toml") or ".toml:" in name):
        fname, _, table = name.partition(".toml")
        fname += ".toml"
        table = table.lstrip(":")
        data = _read_toml(Path(fname))
        vehicles = {k: v for k, v in data.items() if isinstance(v, Mapping)}
        if not table:
            if len(vehicles) != 1:
                raise ConfigError(f"vehicle file {fname} holds {len(vehicles)} vehicle tables "
                                  f"{sorted(vehicles)}; name one as {fname}:NAME")
            table = next(iter(vehicles))
        if table not in vehicles:
            raise ConfigError(f"vehicle file {fname} has no table {table!r}; "
                              f"available: {sorted(vehicles)}")
        return vehicle_from_table(table, vehicles[table])
    data = _read_toml(Path(path) if path else None)
    if name not in data:
        raise ConfigError(f"unknown vehicle {name!r}; available: {sorted(data)}")
    return vehicle_from_table(name, data[name])


def field_names() -> list[str]:
    """Names of the dataclass fields of :class:`VehicleParams` (for documentation / CLI)."""
    return [f.name for f in fields(VehicleParams)]
