"""Mission report: per-step results, flight figures, timing; JSON and PNG plots."""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cfindi.mission.criteria import CriterionResult


@dataclass
class StepReport:
    index: int
    title: str
    type: str
    t_start: float  #: host time since the mission start [s]
    t_end: float
    results: list[CriterionResult] = field(default_factory=list)
    figures: dict[str, float] = field(default_factory=dict)  #: e.g. max_error_m, settling_time_s
    message: str = ""

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.results)

    def to_dict(self) -> dict:
        return {"index": self.index, "title": self.title, "type": self.type,
                "t_start": self.t_start, "t_end": self.t_end, "passed": self.passed,
                "criteria": [r.to_dict() for r in self.results], "figures": self.figures,
                "message": self.message}


@dataclass
class MissionReport:
    mission: str
    mode: str
    uri: str
    status: str = "running"  #: completed | aborted | cancelled | error | refused (nothing flown)
    reason: str = ""
    steps: list[StepReport] = field(default_factory=list)
    loop: dict[str, Any] = field(default_factory=dict)
    link: dict[str, Any] = field(default_factory=dict)
    budget: dict[str, Any] = field(default_factory=dict)
    upload: dict[str, Any] = field(default_factory=dict)
    failsafe_events: list[tuple[float, str, str]] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    thrust_map: str = ""
    gains: str = ""
    log: str = ""
    plots: list[str] = field(default_factory=list)
    duration_s: float = 0.0

    @property
    def passed(self) -> bool:
        return self.status == "completed" and all(s.passed for s in self.steps)

    def to_dict(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if k != "steps"}
        d["steps"] = [s.to_dict() for s in self.steps]
        d["passed"] = self.passed
        return d

    def write_json(self, path: str | Path) -> Path:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(_clean(self.to_dict()), indent=2) + "\n", encoding="utf-8")
        return p

    def lines(self) -> list[str]:
        """Human-readable summary lines."""
        out = [f"mission {self.mission} ({self.mode}) on {self.uri}: {self.status.upper()}"
               + (f" - {self.reason}" if self.reason else "")
               + f"; {'PASS' if self.passed else 'FAIL'}"]
        for s in self.steps:
            for r in s.results:
                out.append(f"  [{'ok' if r.passed else 'FAIL'}] {s.title}: {r.criterion}: {r.detail}")
        if self.loop:
            lp = self.loop
            out.append(f"  loop {lp.get('rate_hz', math.nan):.1f} Hz, jitter p99 "
                       f"{lp.get('jitter_p99_ms', math.nan):.2f} ms, latency p50/p99 "
                       f"{lp.get('latency_p50_ms', math.nan):.3f}/{lp.get('latency_p99_ms', math.nan):.3f} ms")
        for k, v in self.summary.items():
            out.append(f"  {k}: {v:.4g}" if isinstance(v, float) else f"  {k}: {v}")
        return out


def _clean(o: Any) -> Any:
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, (np.floating, float)):
        f = float(o)
        return f if math.isfinite(f) else None
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, (np.bool_,)):
        return bool(o)
    return o


def save_plots(out_dir: str | Path, name: str, arrays: dict[str, np.ndarray],
               steps: list[StepReport]) -> list[str]:
    """Position vs reference per axis (+ truth when the mock provides it), and the error norm."""
    from cfindi.plotting import Curve, Panel, save_figure

    t = arrays["t_host"]
    if len(t) < 2:
        return []
    t = t - t[0]
    panels = []
    for i, ax in enumerate("NED"):
        curves = [Curve(t, arrays["pos"][:, i], f"{ax} estimate"),
                  Curve(t, arrays["ref"][:, i], f"{ax} reference", dashed=True)]
        if np.any(np.isfinite(arrays["truth"][:, i])):
            curves.append(Curve(t, arrays["truth"][:, i], f"{ax} truth (mock)", width=1.0))
        panels.append(Panel(curves, ylabel=f"{ax} [m]"))
    err = np.linalg.norm(arrays["pos"] - arrays["ref"], axis=1)
    panels.append(Panel([Curve(t, err, "|position - reference|")], ylabel="error [m]",
                        hlines=(0.05,)))
    p = Path(out_dir) / f"{name}_position.png"
    save_figure(p, panels, title=f"{name}: position tracking")
    return [str(p)]


def summarise(rep: MissionReport) -> dict:
    """Headline figures: hover error, step tracking, disturbance rejection."""
    out: dict = {}
    for s in rep.steps:
        for r in s.results:
            if s.type == "hover":
                out.setdefault("hover_max_error_m", r.value)
            elif s.type == "steps" and "settle" in r.criterion:
                out.setdefault("steps_worst_settled_error_m", 0.0)
                out["steps_worst_settled_error_m"] = max(out["steps_worst_settled_error_m"], r.value)
            elif s.type == "disturb" and "deviation" in r.criterion:
                out.setdefault("disturbance_max_deviation_m", r.value)
            elif s.type == "disturb" and "settle" in r.criterion:
                out.setdefault("disturbance_recovery", r.detail)
    return out
