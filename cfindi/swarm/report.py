"""Swarm report: every vehicle's mission report, separation, swarm events; JSON + Markdown."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cfindi.mission.report import MissionReport, _clean


@dataclass
class SwarmReport:
    mission: str
    status: str = "running"  #: completed | aborted | cancelled | refused | error
    reason: str = ""
    vehicles: dict[str, MissionReport] = field(default_factory=dict)
    notes: dict[str, list[str]] = field(default_factory=dict)  #: swarm events per vehicle
    events: list[dict[str, Any]] = field(default_factory=list)  #: separation trips, holds
    preflight: list[str] = field(default_factory=list)
    budget: dict[str, Any] = field(default_factory=dict)
    min_separation_m: float = math.nan  #: configured limit [m]
    closest_estimated_m: float = math.inf  #: smallest estimated separation seen [m]
    closest_pair: tuple[str, str] | None = None
    loop: str = "threads"  #: how the vehicles' flight loops ran
    duration_s: float = 0.0

    @property
    def passed(self) -> bool:
        return (self.status == "completed" and bool(self.vehicles)
                and all(r.passed for r in self.vehicles.values()))

    def to_dict(self) -> dict:
        return _clean({
            "mission": self.mission, "status": self.status, "reason": self.reason,
            "passed": self.passed, "loop": self.loop, "duration_s": self.duration_s,
            "min_separation_m": self.min_separation_m,
            "closest_estimated_m": self.closest_estimated_m,
            "closest_pair": list(self.closest_pair) if self.closest_pair else None,
            "preflight": self.preflight, "budget": self.budget, "events": self.events,
            "vehicles": {n: dict(r.to_dict(), swarm_notes=self.notes.get(n, []))
                         for n, r in self.vehicles.items()},
        })

    def write_json(self, path: str | Path) -> Path:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(self.to_dict(), indent=2, allow_nan=False), encoding="utf-8")
        return p

    def markdown(self) -> str:
        v = "PASS" if self.passed else "FAIL"
        out = [f"# Swarm mission {self.mission}: {self.status} ({v})", ""]
        if self.reason:
            out += [f"Reason: {self.reason}", ""]
        out += [f"Flight loops: {self.loop}. Minimum separation limit {self.min_separation_m:g} m; "
                f"closest estimated approach {self.closest_estimated_m:.3f} m"
                + (f" ({' / '.join(self.closest_pair)})" if self.closest_pair else "") + ".", ""]
        if self.preflight:
            out += ["## Preflight", ""] + [f"- {line}" for line in self.preflight] + [""]
        out += ["## Vehicles", "", "| vehicle | mode | status | pass | steps passed | log |",
                "|---|---|---|---|---|---|"]
        for n, r in self.vehicles.items():
            ok = sum(s.passed for s in r.steps)
            out.append(f"| {n} | {r.mode} | {r.status} | {'yes' if r.passed else 'no'} | "
                       f"{ok}/{len(r.steps)} | {r.log or '-'} |")
        out.append("")
        for n, r in self.vehicles.items():
            out += [f"### {n}", ""] + [f"    {line}" for line in r.lines()]
            out += [f"- {s}" for s in self.notes.get(n, [])] + [""]
        if self.events:
            out += ["## Swarm events", ""] + [f"- t = {e['t']:.2f} s: {e['text']}"
                                              for e in self.events] + [""]
        return "\n".join(out)

    def lines(self) -> list[str]:
        head = [f"swarm {self.mission}: {self.status} - {'PASS' if self.passed else 'FAIL'}"
                + (f" ({self.reason})" if self.reason else "")]
        for n, r in self.vehicles.items():
            head.append(f"  {n}: {r.status} {'PASS' if r.passed else 'FAIL'}"
                        + (f" ({r.reason})" if r.reason else ""))
        head.append(f"  closest estimated approach {self.closest_estimated_m:.3f} m "
                    f"(limit {self.min_separation_m:g} m)")
        return head

    def write(self, out_dir: str | Path) -> tuple[Path, Path]:
        d = Path(out_dir)
        j = self.write_json(d / f"{self.mission}_swarm_report.json")
        m = d / f"{self.mission}_swarm_report.md"
        m.write_text(self.markdown(), encoding="utf-8")
        return j, m
