"""Thesis-form INDI gains: ``data/gains.toml`` -> frozen :class:`ThesisGains` (SI inside).

Offboard outer loop: :data:`OUTER_GAIN_RANGES` are the safe ranges of every gain the host outer
loop uses (one row per vector component), :func:`check_outer_gains` refuses a set outside them,
:func:`edit_outer_gains` makes a validated edited copy (the GUI's gain editor),
:func:`resolve_gains` turns a set name *or* a :class:`ThesisGains` object into a checked set.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from cfindi import frames
from cfindi import tomlio
from cfindi.errors import ConfigError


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
    #: set name ("thesis", "firmware_like", "firmware_like (edited)"); "" when built in code
    name: str = field(default="", compare=False)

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
    return ThesisGains(sources=sources, name=name, **kw)


def load_gains(name: str = "thesis", path: str | Path | None = None) -> ThesisGains:
    """Load gain set ``name`` from ``cfindi/control/data/gains.toml`` (or ``path``)."""
    data = _read_gain_file(path)
    if name not in data:
        raise ConfigError(f"unknown gain set {name!r}; available: {sorted(data)}")
    return gains_from_table(name, data[name])


def gain_set_names(path: str | Path | None = None) -> list[str]:
    """Names of the gain sets in ``data/gains.toml`` (or ``path``), in file order."""
    return list(_read_gain_file(path))


def _read_gain_file(path: str | Path | None) -> dict[str, Any]:
    if path is None:
        return tomlio.load_resource("cfindi.control", "data/gains.toml", "gain file")
    return tomlio.load_file(path, "gain file")



# ---- offboard outer loop: safe ranges and editing ----------------------------------------------
#
# The host outer loop (ThesisOuterLoop at 100 Hz, the firmware INDI tracking its attitude) is,
# per horizontal axis and linearised: x'' = A(s) nu, nu = K_v (K_xi (x_ref - x) - x'), with
# A(s) = K_eta K_omega / (s^2 + K_omega s + K_eta K_omega) e^{-s tau} the firmware attitude loop
# (ctrlINDI.ref_err_p = 5, ref_rate_p = 24 by default) and tau = 15 ms (one 100 Hz period plus
# transport). Every corner of the K_xi x K_v box below (with K_v >= K_xi) keeps a phase margin
# >= 15 deg and a gain margin >= 6 dB in that model (tests/control/test_gain_ranges.py computes
# it; worst corner K_v = 6, K_xi = 1.5: 17.7 deg, 6.4 dB); K_v = 10, K_xi = 3 is unstable.
_LIN = ("[LIN] linearised outer loop on the firmware attitude loop, PM >= 15 deg, GM >= 6 dB at "
        "every corner (docs/link-missions.md, tests/control/test_gain_ranges.py)")
_DAMP = "[LIN] with K_v >= K_xi the ideal double-integrator loop has zeta = sqrt(K_v/K_xi)/2 >= 0.5"


@dataclass(frozen=True)
class GainRange:
    """Safe range [lo, hi] of one outer-loop gain: component ``index`` (0..2 = N, E, D) of a
    vector field, or the scalar ``field`` (index None). In the editor unit ``unit`` (``deg`` for
    ``max_tilt``, SI otherwise); ``source`` says where the limits come from."""

    field: str
    index: int | None
    lo: float
    hi: float
    unit: str
    source: str

    @property
    def key(self) -> str:
        """Editor key: ``k_xi.n`` / ``k_xi.e`` / ``k_xi.d`` for vectors, the field name else."""
        return self.field if self.index is None else f"{self.field}.{'ned'[self.index]}"

    def to_si(self, v: float) -> float:
        return float(frames.deg2rad(v)) if self.unit == "deg" else float(v)

    def from_si(self, v: float) -> float:
        return float(frames.rad2deg(v)) if self.unit == "deg" else float(v)


def _vec(field_: str, lo: float, hi: float, unit: str, source: str) -> tuple[GainRange, ...]:
    return tuple(GainRange(field_, i, lo, hi, unit, source) for i in range(3))


#: Every gain the offboard outer loop uses, with its safe range (editor units).
OUTER_GAIN_RANGES: tuple[GainRange, ...] = (
    *_vec("k_xi", 0.2, 1.5, "1/s", _LIN + "; >= 0.2: position held against drift"),
    *_vec("k_v", 0.5, 6.0, "1/s", _LIN),
    *_vec("max_vel", 0.1, 2.0, "m/s", "[ENG] <= 2 m/s: stopping distance v^2/(2 max_acc) stays "
          "well inside the default 2 m geofence"),
    *_vec("max_acc", 0.5, 6.0, "m/s^2", "[ENG] 6 m/s^2 ~ g tan(31 deg): beyond the tilt clamp "
          "the horizontal command saturates anyway; vertically below thrust_max/m - g"),
    GainRange("max_tilt", None, 2.0, 30.0, "deg", "[ENG] <= 30 deg (the thesis set's clamp; the "
              "offboard safety clamps commands at SafetyConfig.tilt_max too)"),
    GainRange("filter_wn", None, 20.0, 100.0, "rad/s", "[ENG] H(z) at the 100 Hz outer rate: "
              "wn Ts <= 1 (discretisation), far below Nyquist 314 rad/s; >= 20 rad/s keeps its lag "
              "at the loop crossover (<= 6 rad/s) small"),
    GainRange("filter_zeta", None, 0.4, 1.2, "-", "[ENG] around the thesis 0.55 / firmware 0.707"),
    GainRange("thrust_max_frac", None, 0.5, 0.95, "-", "[ENG] <= 0.95 (room for attitude "
              "control); >= 0.5: enough to climb and recover"),
)
RANGE_BY_KEY: dict[str, GainRange] = {r.key: r for r in OUTER_GAIN_RANGES}


def _get(g: ThesisGains, r: GainRange) -> float:
    v = getattr(g, r.field)
    return float(v if r.index is None else v[r.index])


def outer_gain_values(g: ThesisGains) -> dict[str, float]:
    """Every outer-loop gain of ``g`` by editor key, in editor units (``max_tilt`` in deg)."""
    return {r.key: r.from_si(_get(g, r)) for r in OUTER_GAIN_RANGES}


def _problems(values: Mapping[str, float]) -> list[str]:
    bad = []
    for key, v in values.items():
        r = RANGE_BY_KEY[key]
        if not math.isfinite(v):
            bad.append(f"{key} = {v!r} is not a finite number")
        elif not r.lo - 1e-9 * abs(r.lo) <= v <= r.hi + 1e-9 * abs(r.hi):
            bad.append(f"{key} = {v:g} {r.unit} outside the safe range [{r.lo:g}, {r.hi:g}] "
                       f"({r.source})")
    for axis in "ned":
        kxi, kv = values.get(f"k_xi.{axis}"), values.get(f"k_v.{axis}")
        if kxi is not None and kv is not None and math.isfinite(kxi) and math.isfinite(kv) \
                and kv < kxi:
            bad.append(f"k_v.{axis} = {kv:g} < k_xi.{axis} = {kxi:g}: {_DAMP}")
    return bad


def check_outer_gains(g: ThesisGains) -> ThesisGains:
    """``g`` if every outer-loop gain is inside :data:`OUTER_GAIN_RANGES`, else ConfigError
    listing every problem."""
    bad = _problems(outer_gain_values(g))
    if bad:
        raise ConfigError(f"offboard gain set {g.name or '(unnamed)'!r} refused:\n  "
                          + "\n  ".join(bad))
    return g


def edit_outer_gains(base: ThesisGains, changes: Mapping[str, Any],
                     name: str | None = None) -> ThesisGains:
    """Copy of ``base`` with outer-loop gains replaced (``{"k_xi.n": 1.2, "max_tilt": 15}``,
    editor units; text is parsed as numbers), checked against the safe ranges.

    Raises:
        ConfigError: unknown key, not a number, NaN/inf, outside its range (every problem listed).
    """
    values = outer_gain_values(base)
    bad = []
    for key, v in changes.items():
        if key not in RANGE_BY_KEY:
            bad.append(f"{key!r} is not an outer-loop gain (known: {', '.join(RANGE_BY_KEY)})")
            continue
        try:
            if isinstance(v, bool):
                raise ValueError
            values[key] = float(v)
        except (TypeError, ValueError):
            bad.append(f"{key} = {v!r} is not a number")
    bad += _problems(values)
    if bad:
        raise ConfigError("offboard gains refused, nothing changed:\n  " + "\n  ".join(bad))
    kw: dict[str, Any] = {}
    for r in OUTER_GAIN_RANGES:
        si = r.to_si(values[r.key])
        if r.index is None:
            kw[r.field] = si
        else:
            vec = list(kw.get(r.field, getattr(base, r.field)))
            vec[r.index] = si
            kw[r.field] = tuple(vec)
    old = outer_gain_values(base)
    edited = [k for k in RANGE_BY_KEY if k in changes and values[k] != old[k]]
    label = name or (f"{base.name or 'gains'} (edited: {', '.join(edited)})" if edited
                     else base.name)
    return base.with_(name=label, **kw)


def describe_outer_gains(g: ThesisGains) -> str:
    """One line: the set's name and every outer-loop gain (editor units)."""
    vals = outer_gain_values(g)
    parts = []
    for field_ in dict.fromkeys(r.field for r in OUTER_GAIN_RANGES):
        rs = [r for r in OUTER_GAIN_RANGES if r.field == field_]
        num = "/".join(f"{vals[r.key]:.4g}" for r in rs)
        parts.append(f"{field_}={num} {rs[0].unit}".rstrip(" -"))
    return f"{g.name or '(unnamed)'}: " + ", ".join(parts)


def resolve_gains(gains: str | ThesisGains | None, default: str = "firmware_like") -> ThesisGains:
    """A checked offboard gain set from a set name, a :class:`ThesisGains` or None (default)."""
    if gains is None:
        gains = default
    if isinstance(gains, str):
        gains = load_gains(gains)
    if not isinstance(gains, ThesisGains):
        raise ConfigError(f"gains must be a set name or a ThesisGains, got {type(gains).__name__}")
    return check_outer_gains(gains)
