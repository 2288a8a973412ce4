"""The tune's report: one object (returned by the library call), Markdown + HTML + JSON + PNG."""
from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


def clean(x: Any) -> Any:
    """JSON-safe copy (NaN/inf -> None, numpy -> float)."""
    if isinstance(x, dict):
        return {str(k): clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


@dataclass
class TuneReport:
    uri: str
    mode: str
    out: str
    status: str = "running"     #: completed | refused | failed | cancelled | error
    reason: str = ""
    stages: dict[str, Any] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)

    @property
    def verdict(self) -> str:
        """better | unchanged | no better | worse | refused | failed ..."""
        if self.status != "completed":
            return self.status
        return self.stages.get("report", {}).get("data", {}).get("verdict", "unknown")

    @property
    def exit_code(self) -> int:
        """0 better (or nothing significant to change), 1 not better / failed, 2 refused."""
        if self.status == "refused":
            return 2
        return 0 if self.verdict in ("better", "unchanged") else 1

    @property
    def estimates(self) -> dict[str, dict]:
        return self.stages.get("estimate", {}).get("data", {}).get("estimates", {})

    @property
    def comparison(self) -> list[dict]:
        return self.stages.get("report", {}).get("data", {}).get("rows", [])

    def fill(self, state: dict) -> None:
        self.stages = dict(state.get("stages", {}))

    def to_dict(self) -> dict:
        return {"uri": self.uri, "mode": self.mode, "status": self.status, "reason": self.reason,
                "verdict": self.verdict, "exit_code": self.exit_code, "stages": self.stages,
                "files": self.files}

    def markdown(self) -> str:
        L = [f"# cfindi tune: {self.verdict}", "",
             f"- vehicle `{self.uri}`, mode **{self.mode}**, status **{self.status}**"
             + (f": {self.reason}" if self.reason else ""), f"- exit code {self.exit_code}", "",
             "## Stages", "", "| stage | status | note |", "|---|---|---|"]
        for n, s in self.stages.items():
            L.append(f"| {n} | {s.get('status')} | {s.get('reason', '')} |")
        if self.estimates:
            L += ["", "## Estimates (95 % intervals)", "",
                  "| quantity | current | estimate | ± 95 % | status | significant | proposed |",
                  "|---|---|---|---|---|---|---|"]
            for n, e in self.estimates.items():
                L.append(f"| {n} | {_f(e['current'])} | {_f(e['value'])} | {_f(e['ci95'])} | "
                         f"{e['status']} | {'yes' if e['significant'] else 'no'} | "
                         f"{_f(e['proposed'])} |")
        ap = self.stages.get("apply", {}).get("data", {})
        if ap.get("nothing_significant"):
            L += ["", "Nothing significant changes: every identified interval contains the "
                      "current value (or the quantity was not identifiable); nothing uploaded."]
        elif ap.get("updates"):
            L += ["", "## Uploaded", ""] + [f"- `{k}` = {_f(v)}" for k, v in ap["updates"].items()]
        if self.comparison:
            L += ["", "## Before / after (validation mission)", "",
                  "Means ± sample standard deviation over the flights of each side (n). A "
                  "criterion changed when the difference of the means exceeds both 10 % (and "
                  "a minimum in metres) and the 95 % Welch half-width of the difference.", "",
                  "| criterion | before | after | n | threshold | change |",
                  "|---|---|---|---|---|---|"]
            for r in self.comparison:
                sd = lambda x: "" if x is None or x != x else f" ± {x:.2g}"  # noqa: E731
                L.append(f"| {r['criterion']} | {r['before']:.4g}{sd(r.get('before_sd'))} | "
                         f"{r['after']:.4g}{sd(r.get('after_sd'))} | "
                         f"{r.get('n_before', 1)}/{r.get('n_after', 1)} | "
                         f"{_f(r.get('threshold', float('nan')))} | {r['change']}"
                         f"{'' if r.get('judged', True) else ' (not judged)'} |")
        dist = self.stages.get("report", {}).get("data", {}).get("disturbance", {})
        for when, d in dist.items():
            for e in d.get("events", []):
                L.append(f"- disturbance {when}: {e['kind']} recovery measured "
                         f"{_f(e['recovery_s'])} s, predicted {_f(e['recovery_pred_s'])} s, "
                         f"peak {_f(e['peak'])} m/s²")
            if "error" in d:
                L.append(f"- disturbance {when}: not analysed ({d['error']})")
        if self.files:
            L += ["", "## Files", ""] + [f"- {f}" for f in self.files]
        return "\n".join(L) + "\n"

    def write(self, out: str | Path) -> list[Path]:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        png = self._plot(out / "tune_comparison.png")
        for st in self.stages.values():
            for k in ("plots",):
                self.files += [p for p in st.get("data", {}).get(k, []) if p not in self.files]
        if png is not None:
            self.files.append(str(png))
        md = out / "tune_report.md"
        md.write_text(self.markdown(), encoding="utf-8")
        (out / "tune_report.html").write_text(
            "<html><body><pre>" + html.escape(self.markdown()) + "</pre>"
            + (f'<img src="{png.name}">' if png is not None else "") + "</body></html>\n",
            encoding="utf-8")
        (out / "tune_report.json").write_text(json.dumps(clean(self.to_dict()), indent=2) + "\n",
                                              encoding="utf-8")
        return [md, out / "tune_report.html", out / "tune_report.json"]

    def _plot(self, path: Path) -> Path | None:
        rows = self.comparison
        if not rows:
            return None
        import threading

        if threading.current_thread() is not threading.main_thread():
            return None   # Qt offscreen rendering: main thread only
        import numpy as np

        from cfindi.plotting import Curve, Panel, save_figure

        x = np.arange(len(rows), dtype=float)
        panel = Panel([Curve(x, np.array([r["before"] for r in rows]), "before", symbol="o"),
                       Curve(x, np.array([r["after"] for r in rows]), "after", symbol="s")],
                      xlabel="criterion: " + "; ".join(f"{i} {r['criterion']}"
                                                       for i, r in enumerate(rows)),
                      ylabel="value [m or fraction]", title="validation: before / after")
        return save_figure(path, [panel], title="cfindi tune (smaller is better)")


def _f(x: Any) -> str:
    return "–" if x is None else (f"{x:.5g}" if isinstance(x, float) else str(x))
