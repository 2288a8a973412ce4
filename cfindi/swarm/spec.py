"""Swarm mission files: a ``[[vehicles]]`` list and steps for all of them, some or one.

Format (positions world NED [m], one frame shared by every vehicle: a motion-capture / lighthouse
frame, or the mock's shared world)::

    [mission]                      # every key of a single-vehicle mission, plus:
    name = "pair"
    mode = "offboard"              # default mode of every vehicle
    min_separation = 0.3           # [m] two vehicles closer than this: every vehicle fails safe
    hold_s = 5.0                   # [s] after one vehicle's failsafe the others hold, then land
    reach_tol = 0.1                # [m] "all reach before next": distance to the target
    reach_timeout = 5.0            # [s] ... given up (the step reports it) after this long
    start_tol = 0.3                # [m] preflight: estimate vs declared start

    [[vehicles]]
    name = "a"
    uri = "udp://127.0.0.1:19850"  # or radio://0/80/2M/E7E7E7E701 (several may share a radio)
    start_ned = [0.0, 0.0, 0.0]    # where it stands before take-off
    offset_ned = [0.0, 0.0, 0.0]   # formation offset added to step positions (default: start x, y)
    mode = "onboard"               # optional per-vehicle mode
    gains = "firmware_like"        # optional per-vehicle offboard gain set
    params = "indi.toml"           # optional per-vehicle onboard INDI parameter set

    [[steps]]                      # any single-vehicle step, plus:
    type = "goto"
    pos_ned = [0.5, 0.0, -0.5]     # formation centre: vehicle i flies to pos_ned + offset_i
    duration = 3.0
    vehicles = ["a"]               # who flies it (default: all)
    sync = true                    # all of them start it together (default true)
    wait_all = true                # all reach their targets before anyone goes on (default false)
    absolute = false               # true: pos_ned/targets are not offset per vehicle
    criteria = { max_error = 0.05 }          # evaluated per vehicle
    criteria_for = { a = { max_error = 0.1 } } # per-vehicle criteria replacing the step's

Each vehicle's part is turned into an ordinary :class:`~cfindi.mission.spec.Mission`
(validated by :func:`~cfindi.mission.spec.mission_from_dict`: geofence, flight order, criteria).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cfindi import tomlio
from cfindi.errors import ConfigError
from cfindi.mission.spec import MODES, Mission, mission_from_dict

SWARM_HEAD = {"min_separation": 0.3, "hold_s": 5.0, "reach_tol": 0.1, "reach_timeout": 5.0,
              "start_tol": 0.3}
STEP_EXTRA = ("vehicles", "sync", "wait_all", "absolute", "criteria_for")
VEHICLE_KEYS = {"name", "uri", "start_ned", "offset_ned", "mode", "gains", "params"}


@dataclass(frozen=True)
class StepPlan:
    """Swarm-level facts of one vehicle's step: swarm step index, who takes part, barriers."""

    index: int
    participants: tuple[str, ...]
    sync: bool
    wait_all: bool


@dataclass(frozen=True)
class VehicleSpec:
    name: str
    uri: str
    start_ned: tuple[float, float, float]
    offset_ned: tuple[float, float, float]
    mission: Mission  #: this vehicle's part as a single-vehicle mission
    plan: tuple[StepPlan, ...]  #: per step of ``mission``


@dataclass(frozen=True)
class SwarmMission:
    name: str
    vehicles: tuple[VehicleSpec, ...]
    n_steps: int
    min_separation: float
    hold_s: float
    reach_tol: float
    reach_timeout: float
    start_tol: float
    source: str = "<python>"

    def names(self) -> list[str]:
        return [v.name for v in self.vehicles]

    def with_uris(self, uris: list[str]) -> SwarmMission:
        """The same mission on other URIs (one per vehicle, in order), e.g. ephemeral mocks."""
        if len(uris) != len(self.vehicles):
            raise ConfigError(f"{len(uris)} URI(s) for {len(self.vehicles)} vehicle(s)")
        vs = tuple(VehicleSpec(v.name, u, v.start_ned, v.offset_ned, v.mission, v.plan)
                   for v, u in zip(self.vehicles, uris))
        return SwarmMission(self.name, vs, self.n_steps, self.min_separation, self.hold_s,
                            self.reach_tol, self.reach_timeout, self.start_tol, self.source)


def _vec(v: Any, where: str) -> tuple[float, float, float]:
    ok = isinstance(v, (list, tuple)) and len(v) == 3 and all(
        isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in v)
    if not ok:
        raise ConfigError(f"{where}: expected [x, y, z] (3 finite numbers), got {v!r}")
    return (float(v[0]), float(v[1]), float(v[2]))


def _add(p: Any, o: tuple[float, float, float]) -> Any:
    if not (isinstance(p, list) and len(p) == 3):
        return p  # left to the single-vehicle validation (a clear error there)
    return [p[0] + o[0], p[1] + o[1], p[2] + o[2]]


def _vehicle(i: int, raw: Any, src: str, head: dict) -> dict:
    where = f"{src}: vehicle {i + 1}"
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: must be a table")
    bad = sorted(set(raw) - VEHICLE_KEYS)
    if bad:
        raise ConfigError(f"{where}: unknown key(s) {bad}; allowed {sorted(VEHICLE_KEYS)}")
    name = raw.get("name", f"cf{i + 1}")
    uri = raw.get("uri")
    if not isinstance(name, str) or not name or not isinstance(uri, str) or "://" not in uri:
        raise ConfigError(f"{where}: needs a name (string) and a uri such as udp://127.0.0.1:19850")
    start = _vec(raw.get("start_ned", [0.0, 0.0, 0.0]), f"{where}.start_ned")
    off = _vec(raw.get("offset_ned", [start[0], start[1], 0.0]), f"{where}.offset_ned")
    mode = raw.get("mode", head.get("mode", "offboard"))
    if mode not in MODES:
        raise ConfigError(f"{where}.mode: one of {MODES}, got {mode!r}")
    return {"name": name, "uri": uri, "start": start, "offset": off, "mode": mode,
            "gains": raw.get("gains"), "params": raw.get("params")}


def swarm_from_dict(data: dict[str, Any], *, source: str = "<python>",
                    base: Path | None = None) -> SwarmMission:
    """Validate a swarm mission given as a dict (the TOML structure)."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: mission must be a table")
    unknown = sorted(set(data) - {"mission", "steps", "vehicles"})
    if unknown:
        raise ConfigError(f"{source}: unknown top-level key(s) {unknown}")
    head = dict(data.get("mission", {}))
    extra = {}
    for k, default in SWARM_HEAD.items():
        v = head.pop(k, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ConfigError(f"{source}: [mission] {k} must be a number >= 0, got {v!r}")
        extra[k] = float(v)
    if extra["min_separation"] <= 0:
        raise ConfigError(f"{source}: [mission] min_separation must be > 0 m")
    raw_v = data.get("vehicles")
    if not isinstance(raw_v, list) or not raw_v:
        raise ConfigError(f"{source}: no [[vehicles]] (a swarm mission names its vehicles)")
    vehicles = [_vehicle(i, r, source, head) for i, r in enumerate(raw_v)]
    names = [v["name"] for v in vehicles]
    if len(set(names)) != len(names) or len({v["uri"] for v in vehicles}) != len(vehicles):
        raise ConfigError(f"{source}: vehicle names and URIs must be unique")
    for i, a in enumerate(vehicles):
        for b in vehicles[i + 1:]:
            d = math.dist(a["start"], b["start"])
            if d < extra["min_separation"]:
                raise ConfigError(f"{source}: vehicles {a['name']} and {b['name']} start "
                                  f"{d:.2f} m apart, closer than min_separation "
                                  f"{extra['min_separation']:g} m")
    raw_steps = data.get("steps")
    if not isinstance(raw_steps, list) or not raw_steps:
        raise ConfigError(f"{source}: no [[steps]]")
    specs = []
    for v in vehicles:
        steps, plan = [], []
        for k, raw in enumerate(raw_steps):
            if not isinstance(raw, dict):
                raise ConfigError(f"{source}: step {k + 1}: must be a table")
            who = raw.get("vehicles", names)
            if not isinstance(who, list) or not who or any(w not in names for w in who):
                raise ConfigError(f"{source}: step {k + 1}.vehicles: a non-empty list of "
                                  f"vehicle names out of {names}, got {who!r}")
            flags = {f: raw.get(f, f == "sync") for f in ("sync", "wait_all", "absolute")}
            if not all(isinstance(b, bool) for b in flags.values()):
                raise ConfigError(f"{source}: step {k + 1}: sync/wait_all/absolute are true/false")
            per = raw.get("criteria_for", {})
            if not isinstance(per, dict) or any(n not in names for n in per):
                raise ConfigError(f"{source}: step {k + 1}.criteria_for: a table by vehicle name")
            if v["name"] not in who:
                continue
            s = {key: val for key, val in raw.items() if key not in STEP_EXTRA}
            if v["name"] in per:
                s["criteria"] = per[v["name"]]
            if not flags["absolute"]:
                if "pos_ned" in s:
                    s["pos_ned"] = _add(s["pos_ned"], v["offset"])
                if isinstance(s.get("targets"), list):
                    s["targets"] = [_add(p, v["offset"]) for p in s["targets"]]
            steps.append(s)
            plan.append(StepPlan(k, tuple(w for w in names if w in who), flags["sync"],
                                 flags["wait_all"]))
        h = dict(head, name=f"{head.get('name', Path(source).stem)}_{v['name']}", mode=v["mode"])
        for key in ("gains", "params"):
            if v[key] is not None:
                h[key] = v[key]
        m = mission_from_dict({"mission": h, "steps": steps},
                              source=f"{source} [vehicle {v['name']}]", base=base)
        specs.append(VehicleSpec(v["name"], v["uri"], v["start"], v["offset"], m, tuple(plan)))
    return SwarmMission(str(head.get("name", Path(source).stem)), tuple(specs), len(raw_steps),
                        source=source, **extra)


def is_swarm_file(path: str | Path) -> bool:
    """True if the TOML file has a ``[[vehicles]]`` list (else it is a single-vehicle mission)."""
    try:
        return "vehicles" in tomlio.load_file(path)
    except ConfigError:
        return False


def load_swarm_mission(path: str | Path) -> SwarmMission:
    """Read and validate a swarm mission TOML file (raises ConfigError, never sends anything)."""
    p = Path(path)
    data = tomlio.load_file(p, "mission file")
    return swarm_from_dict(data, source=str(p), base=p.parent)
