"""Thesis-form INDI gains: ``data/gains.toml`` -> frozen :class:`ThesisGains` (SI inside)."""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from cfindi.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ThesisGains:
    """Gains and limits of the thesis INDI (Figs 2-3, 2-5). Angles in rad, rates in rad/s."""

    k_eta: Vec3 = (4.0, 4.0, 4.0)  #: attitude P [1/s] (roll, pitch, yaw)
    k_omega: Vec3 = (10.0, 10.0, 10.0)  #: rate P [1/s]
    k_xi: Vec3 = (0.7, 0.7, 0.7)  #: position P [1/s] (N, E, D)
    k_v: Vec3 = (1.5, 1.5, 1.5)  #: velocity P [1/s]
    filter_wn: float = 50.0  #: H(z) natural frequency [rad/s] (all fed-back signals)
    filter_zeta: float = 0.55  #: H(z) damping [-]
    inner_rate_hz: float = 500.0
    outer_rate_hz: float = 500.0  #: must divide inner_rate_hz (500 or 100)
    max_tilt: float = math.radians(30.0)  #: |φ_c|, |θ_c| limit [rad]
    max_rate: float = math.radians(400.0)  #: |ω_ref| limit [rad/s]
    max_ang_acc: float = 300.0  #: |ν_ω̇| limit [rad/s²]
    max_vel: Vec3 = (2.0, 2.0, 1.0)  #: |v_ref| limit [m/s]
    max_acc: Vec3 = (5.0, 5.0, 5.0)  #: |ν_v̇| limit [m/s²]
    thrust_max_frac: float = 0.95  #: T_c ≤ frac · max thrust of the vehicle
    thrust_min: float = 0.0  #: T_c ≥ thrust_min [N]
    omega_floor_frac: float = 0.3  #: G1 linearised at max(Ω_f, frac · Ω_hover)
    rotor_feedback: str = "model"  #: "model" (A'(z), Fig 3-6) or "measured"
    outer_thrust_feedback: str = "command"  #: "command" (T0 = A'H T_c, §3.3.4) or "rotor"
    sources: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        _validate(self)

    def with_(self, **changes: Any) -> "ThesisGains":
        """Validated copy with fields replaced (e.g. ``g.with_(outer_rate_hz=100.0)``)."""
        return replace(self, **changes)

    @property
    def outer_decimation(self) -> int:
        """Inner-loop steps per outer-loop step."""
        return int(round(self.inner_rate_hz / self.outer_rate_hz))


_ANGLE_DEG = ("max_tilt", "max_rate")  # given in deg / deg/s in the TOML
_VEC = ("k_eta", "k_omega", "k_xi", "k_v", "max_vel", "max_acc")
_CHOICES = {"rotor_feedback": ("model", "measured"), "outer_thrust_feedback": ("command", "rotor")}


def _finite_pos(name: str, v: Any, allow_zero: bool = False) -> None:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    if not ok or v < 0 or (v == 0 and not allow_zero):
        raise ConfigError(f"gain {name!r} must be a finite {'non-negative' if allow_zero else 'positive'}"
                          f" number, got {v!r}")


def _validate(g: ThesisGains) -> None:
    for k in _VEC:
        v = getattr(g, k)
        if not isinstance(v, tuple) or len(v) != 3:
            raise ConfigError(f"gain {k!r} must be 3 numbers, got {v!r}")
        for x in v:
            _finite_pos(k, x, allow_zero=k.startswith("k_"))
    for k in ("filter_wn", "filter_zeta", "inner_rate_hz", "outer_rate_hz", "max_tilt", "max_rate",
              "max_ang_acc", "thrust_max_frac"):
        _finite_pos(k, getattr(g, k))
    _finite_pos("thrust_min", g.thrust_min, allow_zero=True)
    _finite_pos("omega_floor_frac", g.omega_floor_frac, allow_zero=True)
    if g.max_tilt >= math.pi / 2:
        raise ConfigError(f"max_tilt must be < 90 deg, got {math.degrees(g.max_tilt)} deg")
    ratio = g.inner_rate_hz / g.outer_rate_hz
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
        raise ConfigError(f"outer_rate_hz ({g.outer_rate_hz}) must divide inner_rate_hz "
                          f"({g.inner_rate_hz})")
    for k, allowed in _CHOICES.items():
        if getattr(g, k) not in allowed:
            raise ConfigError(f"{k} must be one of {allowed}, got {getattr(g, k)!r}")


def gains_from_table(name: str, table: Mapping[str, Any]) -> ThesisGains:
    """Build :class:`ThesisGains` from one TOML table of ``{value, unit, source}`` entries."""
    known = set(ThesisGains.__dataclass_fields__) - {"sources"}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(f"gain set {name!r}: unknown field(s) {unknown}")
    kw: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for key, entry in table.items():
        if not isinstance(entry, Mapping) or "value" not in entry or not str(entry.get("source", "")):
            raise ConfigError(f"gain set {name!r}: {key!r} needs value and source")
        v = entry["value"]
        sources[key] = str(entry["source"])
        if key in _VEC:
            if not isinstance(v, list) or len(v) != 3:
                raise ConfigError(f"gain set {name!r}: {key!r} must be a list of 3 numbers")
            v = tuple(float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else x
                      for x in v)
        elif key in _ANGLE_DEG:
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise ConfigError(f"gain set {name!r}: {key!r} must be a number")
            v = math.radians(v)
        elif key not in _CHOICES and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        kw[key] = v
    return ThesisGains(sources=sources, **kw)


def load_gains(name: str = "thesis", path: str | Path | None = None) -> ThesisGains:
    """Load gain set ``name`` from ``cfindi/control/data/gains.toml`` (or ``path``)."""
    try:
        if path is None:
            text = resources.files("cfindi.control").joinpath("data/gains.toml").read_text("utf-8")
        else:
            text = Path(path).read_text(encoding="utf-8")
        data = tomllib.loads(text)
    except OSError as exc:
        raise ConfigError(f"cannot read gain file {path}: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"gain file {path or 'gains.toml'} is not valid TOML: {exc}") from exc
    if name not in data:
        raise ConfigError(f"unknown gain set {name!r}; available: {sorted(data)}")
    return gains_from_table(name, data[name])
