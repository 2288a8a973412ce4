"""Python equivalent of a mission file: build the same validated :class:`Mission` in code.

    from cfindi.mission.builder import MissionBuilder
    m = (MissionBuilder("demo", mode="offboard", gains="firmware_like")
         .arm().takeoff(0.5, criteria={"settle": {"tol": 0.05, "within": 3.5}}, hold=2.0)
         .hover(3.0, criteria={"max_error": 0.05})
         .steps([(0.5, 0, -0.5), (0, 0, -0.5)], hold=5.0)
         .disturb("attach_mass", duration=4.0, mass=0.005)
         .land().build())
    report = MissionRunner(m, uri="udp://127.0.0.1:19850").run()

Each method appends one ``[[steps]]`` table; :meth:`MissionBuilder.build` runs exactly the
validation a TOML file gets (ConfigError on any problem).
"""
from __future__ import annotations

from typing import Any

from cfindi.mission.spec import Mission, mission_from_dict


class MissionBuilder:
    """Fluent builder; keyword arguments are the step fields of :data:`STEP_FIELDS`."""

    def __init__(self, name: str, *, mode: str = "offboard", **mission: Any) -> None:
        self._head: dict[str, Any] = {"name": name, "mode": mode, **mission}
        self._steps: list[dict[str, Any]] = []

    def _add(self, typ: str, criteria: dict | None, **fields: Any) -> MissionBuilder:
        step: dict[str, Any] = {"type": typ, **{k: v for k, v in fields.items() if v is not None}}
        for k, v in list(step.items()):
            if isinstance(v, tuple):
                step[k] = [list(x) if isinstance(x, tuple) else x for x in v]
        if criteria:
            step["criteria"] = criteria
        self._steps.append(step)
        return self

    def arm(self) -> MissionBuilder:
        return self._add("arm", None)

    def takeoff(self, height: float, duration: float = 2.0, *, hold: float | None = None,
                criteria: dict | None = None) -> MissionBuilder:
        return self._add("takeoff", criteria, height=height, duration=duration, hold=hold)

    def hover(self, duration: float, *, criteria: dict | None = None) -> MissionBuilder:
        return self._add("hover", criteria, duration=duration)

    def go_to(self, pos_ned: tuple[float, float, float], duration: float, *, yaw: float = 0.0,
              ramp: float = 0.0, criteria: dict | None = None) -> MissionBuilder:
        return self._add("goto", criteria, pos_ned=list(pos_ned), duration=duration, yaw=yaw,
                         ramp=ramp)

    def steps(self, targets: list[tuple[float, float, float]], hold: float, *,
              criteria: dict | None = None) -> MissionBuilder:
        return self._add("steps", criteria, targets=[list(t) for t in targets], hold=hold)

    def excite(self, axis: str, amplitude: float, duration: float, *, kind: str = "doublet",
               criteria: dict | None = None, **freq: float) -> MissionBuilder:
        return self._add("excite", criteria, axis=axis, amplitude=amplitude, duration=duration,
                         kind=kind, **freq)

    def disturb(self, action: str, duration: float, *, mass: float | None = None,
                wind_ned: tuple[float, float, float] | None = None,
                criteria: dict | None = None) -> MissionBuilder:
        return self._add("disturb", criteria, action=action, duration=duration, mass=mass,
                         wind_ned=None if wind_ned is None else list(wind_ned))

    def wait(self, duration: float) -> MissionBuilder:
        return self._add("wait", None, duration=duration)

    def land(self, duration: float = 2.0) -> MissionBuilder:
        return self._add("land", None, duration=duration)

    def to_dict(self) -> dict[str, Any]:
        """The TOML structure (``{"mission": ..., "steps": [...]}``)."""
        return {"mission": dict(self._head), "steps": [dict(s) for s in self._steps]}

    def build(self) -> Mission:
        """Validate and return the mission (ConfigError on any problem)."""
        return mission_from_dict(self.to_dict(), source=f"<builder {self._head['name']}>")
