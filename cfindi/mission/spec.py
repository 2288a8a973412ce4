"""Mission files (TOML) -> frozen dataclasses, validated before anything is sent.

Format (every position in the world NED frame [m]: altitude is ``-z``; heights are up [m])::

    [mission]
    name = "demo"
    mode = "offboard"              # required: "onboard" (firmware INDI outer loop) or "offboard"
    params = "indi.toml"           # optional INDI parameter set uploaded before flight (onboard)
    vehicle = "cf21"               # vehicle parameters for the default thrust mapping (offboard)
    thrust_map = "ident.toml"      # optional identification output with K_cmd (offboard)
    gains = "firmware_like"        # offboard outer-loop gain set (cfindi/control/data/gains.toml)
    log = "identification"         # extra logged variables: a list of firmware names, or the
                                   # preset "identification" (gyro, acc, INDI commands)
    telemetry_rate_hz = 100
    [mission.safety]               # optional cfindi.offboard.safety.SafetyConfig fields
    fence_min = [-2.0, -2.0, -2.0]

    [[steps]]
    type = "takeoff"               # arm | takeoff | hover | goto | steps | excite | disturb |
                                   # thrust_steps | wait | land
    height = 0.5
    duration = 2.0
    criteria = { settle = { tol = 0.05, within = 3.0 } }

Step types and their fields are in :data:`STEP_FIELDS`; criteria in :mod:`cfindi.mission.criteria`.
Unknown keys, missing fields, wrong types, non-finite numbers and targets outside the geofence are
all refused with a :class:`~cfindi.errors.ConfigError` naming the file, step and field.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from cfindi.errors import ConfigError
from cfindi.mission.criteria import Criterion, parse_criteria
from cfindi.offboard.safety import SafetyConfig, offboard_heading_error

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

MODES = ("onboard", "offboard")

#: step type -> {field: (kind, required, default)}; kinds: "float", "vec3", "vec3list", "str"
STEP_FIELDS: dict[str, dict[str, tuple[str, bool, Any]]] = {
    "arm": {},
    "takeoff": {"height": ("float", True, None), "duration": ("float", False, 2.0),
                "hold": ("float", False, 1.0)},
    "hover": {"duration": ("float", True, None)},
    "goto": {"pos_ned": ("vec3", True, None), "yaw": ("float", False, 0.0),
             "duration": ("float", True, None), "ramp": ("float", False, 0.0)},
    "steps": {"targets": ("vec3list", True, None), "hold": ("float", True, None),
              "yaw": ("float", False, 0.0)},
    "excite": {"axis": ("str", True, None), "kind": ("str", False, "doublet"),
               "amplitude": ("float", True, None), "duration": ("float", True, None),
               "f0": ("float", False, 0.2), "f1": ("float", False, 2.0)},
    "disturb": {"action": ("str", True, None), "mass": ("float", False, 0.005),
                "wind_ned": ("vec3", False, (0.0, 0.0, 0.0)), "duration": ("float", True, None)},
    "thrust_steps": {"amplitude": ("float", False, 0.1), "hold": ("float", False, 0.4),
                     "repeat": ("float", False, 2.0), "settle": ("float", False, 1.0)},
    "wait": {"duration": ("float", True, None)},
    "land": {"duration": ("float", False, 2.0)},
}
EXCITE_AXES = ("x", "y", "z")
EXCITE_KINDS = ("doublet", "chirp", "step")
DISTURB_ACTIONS = ("attach_mass", "remove_mass", "wind", "calm")


@dataclass(frozen=True)
class Step:
    """One mission step: ``type``, its validated fields (``args``) and pass/fail ``criteria``."""

    index: int
    type: str
    args: dict[str, Any]
    criteria: tuple[Criterion, ...] = ()
    label: str = ""

    def __getattr__(self, name: str) -> Any:  # step.height, step.duration, ...
        try:
            return self.__dict__["args"][name]
        except KeyError:
            raise AttributeError(name) from None

    @property
    def title(self) -> str:
        return self.label or f"{self.index + 1}:{self.type}"


@dataclass(frozen=True)
class Mission:
    """A validated mission."""

    name: str
    mode: str
    steps: tuple[Step, ...]
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    params: Path | None = None
    thrust_map: Path | None = None
    vehicle: str = "cf21"
    telemetry_rate_hz: float = 100.0
    source: str = "<python>"
    gains: str | None = None  #: offboard outer-loop gain set name (None: the runner's default)
    log: tuple[str, ...] = ()  #: extra firmware log variables recorded in the flight log

    @property
    def needs_sim(self) -> bool:
        """True if a step injects a disturbance (mock-only ``sim.*`` parameters)."""
        return any(s.type == "disturb" for s in self.steps)

    def with_mode(self, mode: str | None) -> Mission:
        if mode is None:
            return self
        if mode not in MODES:
            raise ConfigError(f"mode must be one of {MODES}, got {mode!r}")
        _check_headings(self.steps, mode, self.source)
        return Mission(**{f.name: getattr(self, f.name) for f in fields(self)} | {"mode": mode})


def _num(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise ConfigError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def _vec3(v: Any, where: str) -> tuple[float, float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ConfigError(f"{where}: expected [x, y, z] (3 numbers), got {v!r}")
    a, b, c = (_num(x, where) for x in v)
    return (a, b, c)


def _check_fence(p: tuple[float, float, float], safety: SafetyConfig, where: str) -> None:
    if any(not lo <= x <= hi for x, lo, hi in zip(p, safety.fence_min, safety.fence_max)):
        raise ConfigError(f"{where}: target {list(p)} is outside the geofence "
                          f"{list(safety.fence_min)} .. {list(safety.fence_max)}")


def parse_step(index: int, raw: Any, safety: SafetyConfig, src: str) -> Step:
    """Validate one ``[[steps]]`` table."""
    where = f"{src}: step {index + 1}"
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: must be a table")
    raw = dict(raw)
    typ = raw.pop("type", None)
    if typ not in STEP_FIELDS:
        raise ConfigError(f"{where}: unknown or missing type {typ!r}; use one of {sorted(STEP_FIELDS)}")
    where = f"{where} ({typ})"
    label = raw.pop("label", "")
    if not isinstance(label, str):
        raise ConfigError(f"{where}: label must be a string")
    crit_raw = raw.pop("criteria", {})
    spec = STEP_FIELDS[typ]
    unknown = sorted(set(raw) - set(spec))
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {unknown}; allowed {sorted(spec)}")
    args: dict[str, Any] = {}
    for name, (kind, required, default) in spec.items():
        w = f"{where}.{name}"
        if name not in raw:
            if required:
                raise ConfigError(f"{where}: missing required field {name!r}")
            args[name] = default
            continue
        v = raw[name]
        if kind == "float":
            args[name] = _num(v, w)
        elif kind == "vec3":
            args[name] = _vec3(v, w)
        elif kind == "vec3list":
            if not isinstance(v, list) or not v:
                raise ConfigError(f"{w}: expected a non-empty list of [x, y, z]")
            args[name] = tuple(_vec3(p, f"{w}[{k}]") for k, p in enumerate(v))
        else:
            if not isinstance(v, str):
                raise ConfigError(f"{w}: expected a string, got {v!r}")
            args[name] = v
    for key in ("duration", "hold", "height"):
        if key in args and args[key] is not None and not args[key] > 0:
            raise ConfigError(f"{where}.{key}: must be > 0, got {args[key]}")
    if typ == "takeoff":
        _check_fence((0.0, 0.0, safety.ground_z - args["height"]), safety, f"{where}.height")
    if typ == "goto":
        _check_fence(args["pos_ned"], safety, f"{where}.pos_ned")
        if args["ramp"] < 0:
            raise ConfigError(f"{where}.ramp: must be >= 0")
    if typ == "steps":
        for k, p in enumerate(args["targets"]):
            _check_fence(p, safety, f"{where}.targets[{k}]")
    if typ == "excite":
        if args["axis"] not in EXCITE_AXES or args["kind"] not in EXCITE_KINDS:
            raise ConfigError(f"{where}: axis must be one of {EXCITE_AXES}, kind one of {EXCITE_KINDS}")
        if not 0 < abs(args["amplitude"]) <= 0.5:
            raise ConfigError(f"{where}.amplitude: must be within (0, 0.5] m")
        if not 0 < args["f0"] < args["f1"] <= 10:
            raise ConfigError(f"{where}: need 0 < f0 < f1 <= 10 Hz")
    if typ == "thrust_steps":  # open-loop thrust levels: bounded, short, symmetric
        if not 0.02 <= args["amplitude"] <= 0.2 or not 0.2 <= args["hold"] <= 0.8 \
                or args["repeat"] not in (1.0, 2.0, 3.0, 4.0) or not 0.5 <= args["settle"] <= 5:
            raise ConfigError(f"{where}: need amplitude 0.02..0.2 (fraction of hover thrust), "
                              "hold 0.2..0.8 s, repeat 1..4, settle 0.5..5 s")
    if typ == "disturb":
        if args["action"] not in DISTURB_ACTIONS:
            raise ConfigError(f"{where}.action: one of {DISTURB_ACTIONS}, got {args['action']!r}")
        if not 0 < args["mass"] <= 0.02:
            raise ConfigError(f"{where}.mass: must be within (0, 0.02] kg")
        if any(abs(w) > 5 for w in args["wind_ned"]):
            raise ConfigError(f"{where}.wind_ned: components must be within +-5 m/s")
    criteria = parse_criteria(crit_raw, where)
    window = {"takeoff": lambda a: a["duration"] + a["hold"], "steps": lambda a: a["hold"]}.get(
        typ, lambda a: a.get("duration") or 0.0)(args)
    for c in criteria:
        if c.within >= window > 0:
            raise ConfigError(f"{where}.criteria.{c.kind}: 'within/after' = {c.within:g} s is not "
                              f"shorter than the step's {window:g} s window (cannot be evaluated)")
    return Step(index=index, type=typ, args=args, criteria=criteria, label=label)


def _check_headings(steps: tuple[Step, ...], mode: str, src: str) -> None:
    """Offboard flights cannot command a heading (:func:`offboard_heading_error`): refused."""
    if mode != "offboard":
        return
    for s in steps:
        why = offboard_heading_error(getattr(s, "yaw", None))
        if why:
            raise ConfigError(f"{src}: step {s.index + 1} ({s.type}): {why}")


def _flight_order(steps: tuple[Step, ...], src: str) -> None:
    airborne = False
    for s in steps:
        if s.type == "takeoff":
            if airborne:
                raise ConfigError(f"{src}: step {s.index + 1}: takeoff while already airborne")
            airborne = True
        elif s.type == "land":
            if not airborne:
                raise ConfigError(f"{src}: step {s.index + 1}: land before takeoff")
            airborne = False
        elif s.type in ("hover", "goto", "steps", "excite", "disturb", "thrust_steps") \
                and not airborne:
            raise ConfigError(f"{src}: step {s.index + 1} ({s.type}) needs the vehicle airborne "
                              "(add a takeoff step before it)")
    if airborne:
        raise ConfigError(f"{src}: the mission ends airborne; add a land step")


def mission_from_dict(data: dict[str, Any], *, source: str = "<python>", base: Path | None = None,
                      mode: str | None = None) -> Mission:
    """Validate a mission given as a dict (the TOML structure); paths relative to ``base``.

    The flight mode comes from ``[mission] mode`` or from ``mode`` (the caller's explicit
    choice, e.g. ``cfindi fly --mode``, which wins); with neither the mission is refused."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: mission must be a table")
    unknown = sorted(set(data) - {"mission", "steps"})
    if unknown:
        raise ConfigError(f"{source}: unknown top-level key(s) {unknown}")
    if "mission" in data and not isinstance(data["mission"], dict):
        raise ConfigError(f"{source}: 'mission' must be the [mission] table")
    if "mission" not in data and mode is None:
        raise ConfigError(f"{source}: no [mission] table: a mission must state its mode "
                          "(mode = \"onboard\" or \"offboard\", or --mode); nothing is assumed")
    head = dict(data.get("mission", {}))
    allowed = {"name", "mode", "params", "thrust_map", "vehicle", "telemetry_rate_hz", "safety",
               "gains", "log"}
    bad = sorted(set(head) - allowed)
    if bad:
        raise ConfigError(f"{source}: [mission] unknown key(s) {bad}; allowed {sorted(allowed)}")
    if "mode" not in head and mode is None:
        raise ConfigError(f"{source}: [mission] has no mode: say mode = \"onboard\" or "
                          "\"offboard\" (or give --mode); a flight mode is never a silent default")
    mode = head["mode"] if mode is None else mode
    if mode not in MODES:
        raise ConfigError(f"{source}: [mission] mode must be one of {MODES}, got {mode!r}")
    try:
        safety = SafetyConfig(**{k: (tuple(v) if isinstance(v, list) else v)
                                 for k, v in dict(head.get("safety", {})).items()})
    except TypeError as exc:
        raise ConfigError(f"{source}: [mission.safety]: {exc}") from exc
    except ConfigError as exc:
        raise ConfigError(f"{source}: [mission.safety]: {exc}") from exc
    rate = _num(head.get("telemetry_rate_hz", 100.0), f"{source}: telemetry_rate_hz")
    if not 10.0 <= rate <= 100.0:
        raise ConfigError(f"{source}: telemetry_rate_hz must be within 10..100 Hz")
    raw_steps = data.get("steps")
    if not isinstance(raw_steps, list) or not raw_steps:
        raise ConfigError(f"{source}: no [[steps]]")
    steps = tuple(parse_step(i, s, safety, source) for i, s in enumerate(raw_steps))
    _flight_order(steps, source)
    _check_headings(steps, mode, source)
    log = _log_names(head.get("log"), source)
    if any(s.type == "thrust_steps" for s in steps):
        from cfindi.fw import ident_names as FN

        if FN.CMD_THRUST_INDI not in log:
            raise ConfigError(f"{source}: thrust_steps need {FN.CMD_THRUST_INDI} in the mission "
                              "log (log = \"identification\")")

    def path(key: str) -> Path | None:
        v = head.get(key)
        if v is None:
            return None
        if not isinstance(v, str):
            raise ConfigError(f"{source}: [mission] {key} must be a path string")
        p = Path(v)
        if not p.is_absolute() and base is not None:
            p = base / p
        if not p.exists():
            raise ConfigError(f"{source}: [mission] {key} file not found: {p}")
        return p

    return Mission(name=str(head.get("name", Path(source).stem)), mode=mode, steps=steps,
                   safety=safety, params=path("params"), thrust_map=path("thrust_map"),
                   vehicle=str(head.get("vehicle", "cf21")), telemetry_rate_hz=rate, source=source,
                   gains=None if head.get("gains") is None else str(head["gains"]),
                   log=log)


def _log_names(v: Any, source: str) -> tuple[str, ...]:
    """``log`` of [mission]: None, the preset "identification", or a list of firmware names."""
    if v is None:
        return ()
    if v == "identification":
        from cfindi.fw import ident_names as FN

        return FN.GYRO + FN.ACC_BODY + FN.CMD_RPY_INDI + (FN.CMD_THRUST_INDI,)
    if not isinstance(v, list) or not all(isinstance(n, str) and "." in n for n in v):
        raise ConfigError(f"{source}: [mission] log must be \"identification\" or a list of "
                          "firmware names (group.name)")
    return tuple(dict.fromkeys(v))


def load_mission(path: str | Path, *, mode: str | None = None) -> Mission:
    """Read and validate a mission TOML file (raises ConfigError, never sends anything);
    ``mode``: an explicit flight mode that overrides (or supplies) ``[mission] mode``."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise ConfigError(f"mission file not found: {p}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not a text file (byte {exc.start} is not UTF-8): a mission is "
                          "a TOML text file") from exc
    except IsADirectoryError as exc:
        raise ConfigError(f"{p}: is a directory, not a mission file") from exc
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the mission file: {exc.strerror or exc}") from exc
    return mission_from_dict(data, source=str(p), base=p.parent, mode=mode)
