"""Per-step pass/fail criteria, evaluated on the logged position against the step's target.

In a mission file (all distances [m], times [s], relative to the step start)::

    criteria = { settle = { tol = 0.05, within = 3.0 } }   # |e| <= tol from t0+within to the end
    criteria = { max_error = { limit = 0.05, after = 1.0 } }  # max |e| over [t0+after, end]
    criteria = { rms_error = 0.03 }                        # RMS |e| over the whole step
    criteria = { overshoot = 0.2 }                         # fraction of the step size (position steps)
    criteria = { max_deviation = 0.1 }                     # max |e| over the whole step (disturbance)

``axis`` ("xyz" norm, or "x"/"y"/"z") may be added to each table. Pure numpy: ``evaluate`` gets
time [s], positions (N, 3) NED and the (piecewise constant) target (N, 3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cfindi.errors import ConfigError

KINDS = ("settle", "max_error", "rms_error", "overshoot", "max_deviation")
_AXES = {"xyz": slice(0, 3), "x": slice(0, 1), "y": slice(1, 2), "z": slice(2, 3)}


@dataclass(frozen=True)
class Criterion:
    kind: str
    limit: float
    within: float = 0.0  #: settle: time allowed to get inside the band [s]; max_error: 'after'
    axis: str = "xyz"

    def describe(self) -> str:
        ax = "" if self.axis == "xyz" else f" ({self.axis})"
        if self.kind == "settle":
            return f"settles within {self.limit:g} m in {self.within:g} s{ax}"
        if self.kind == "max_error":
            return f"error <= {self.limit:g} m after {self.within:g} s{ax}"
        if self.kind == "rms_error":
            return f"RMS error <= {self.limit:g} m{ax}"
        if self.kind == "overshoot":
            return f"overshoot <= {100 * self.limit:g} % of the step{ax}"
        return f"deviation <= {self.limit:g} m{ax}"


@dataclass(frozen=True)
class CriterionResult:
    criterion: str
    passed: bool
    value: float  #: measured figure in the criterion's unit (m, or fraction for overshoot)
    limit: float
    detail: str = ""

    def to_dict(self) -> dict:
        return {"criterion": self.criterion, "passed": self.passed, "value": self.value,
                "limit": self.limit, "detail": self.detail}


def parse_criteria(raw: Any, where: str) -> tuple[Criterion, ...]:
    """``criteria`` table of a step -> Criterion tuple (ConfigError on anything malformed)."""
    if raw in (None, {}):
        return ()
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}.criteria: must be a table")
    out = []
    for kind, spec in raw.items():
        w = f"{where}.criteria.{kind}"
        if kind not in KINDS:
            raise ConfigError(f"{w}: unknown criterion; use one of {KINDS}")
        if not isinstance(spec, dict):
            spec = {"limit": spec} if kind != "settle" else spec
        if not isinstance(spec, dict):
            raise ConfigError(f"{w}: must be a number or a table")
        spec = dict(spec)
        key = "tol" if kind == "settle" else "limit"
        allowed = {key, "axis", "within" if kind == "settle" else "after"}
        if set(spec) - allowed:
            raise ConfigError(f"{w}: unknown key(s) {sorted(set(spec) - allowed)}; allowed {sorted(allowed)}")
        if key not in spec:
            raise ConfigError(f"{w}: missing {key!r}")
        lim = spec[key]
        within = spec.get("within", spec.get("after", 0.0))
        for name, v in ((key, lim), ("within/after", within)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ConfigError(f"{w}.{name}: expected a finite number >= 0, got {v!r}")
        if kind == "settle" and "within" not in spec:
            raise ConfigError(f"{w}: missing 'within' (seconds allowed to settle)")
        if lim <= 0:
            raise ConfigError(f"{w}.{key}: must be > 0")
        axis = spec.get("axis", "xyz")
        if axis not in _AXES:
            raise ConfigError(f"{w}.axis: one of {sorted(_AXES)}, got {axis!r}")
        out.append(Criterion(kind, float(lim), float(within), axis))
    return tuple(out)


def _err(pos: NDArray[np.float64], target: NDArray[np.float64], axis: str) -> NDArray[np.float64]:
    return np.linalg.norm((pos - target)[:, _AXES[axis]], axis=1)


def settling_time(t: NDArray[np.float64], err: NDArray[np.float64], tol: float) -> float:
    """Time from t[0] after which ``err`` stays <= tol (inf if it never settles)."""
    outside = np.nonzero(err > tol)[0]
    if len(outside) == 0:
        return 0.0
    last = outside[-1]
    return math.inf if last + 1 >= len(t) else float(t[last + 1] - t[0])


def evaluate(c: Criterion, t: NDArray[np.float64], pos: NDArray[np.float64],
             target: NDArray[np.float64], start: NDArray[np.float64] | None = None) -> CriterionResult:
    """Evaluate one criterion over a step window (``t`` from the step start).

    Args:
        t: times [s] (N,), pos / target: NED positions [m] (N, 3); start: position at the step
            start (overshoot only). NaN rows (missing samples) are ignored.
    """
    ok = np.all(np.isfinite(pos), axis=1) & np.all(np.isfinite(target), axis=1)
    t, pos, target = t[ok], pos[ok], target[ok]
    desc = c.describe()
    if len(t) < 2:
        return CriterionResult(desc, False, math.nan, c.limit, "no telemetry in this step")
    t = t - t[0]
    err = _err(pos, target, c.axis)
    if c.kind == "settle":
        ts = settling_time(t, err, c.limit)
        win = t >= c.within
        worst = float(err[win].max()) if np.any(win) else math.nan
        passed = bool(np.any(win) and worst <= c.limit)
        return CriterionResult(desc, passed, worst, c.limit,
                               f"settling time {ts:.2f} s; worst error after {c.within:g} s {worst:.3f} m")
    if c.kind in ("max_error", "max_deviation"):
        win = t >= (c.within if c.kind == "max_error" else 0.0)
        worst = float(err[win].max()) if np.any(win) else math.nan
        return CriterionResult(desc, bool(worst <= c.limit), worst, c.limit,
                               f"max error {worst:.3f} m at t={float(t[win][np.argmax(err[win])]):.2f} s")
    if c.kind == "rms_error":
        rms = float(np.sqrt(np.mean(err ** 2)))
        return CriterionResult(desc, bool(rms <= c.limit), rms, c.limit, f"RMS {rms:.3f} m")
    # overshoot: projection beyond the final target along the step direction
    p0 = pos[0] if start is None else np.asarray(start, float)
    d = (target[-1] - p0)[_AXES[c.axis]]
    size = float(np.linalg.norm(d))
    if size < 1e-3:
        return CriterionResult(desc, True, 0.0, c.limit, "no step (target = start)")
    u = d / size
    beyond = ((pos - target[-1])[:, _AXES[c.axis]] @ u)
    ov = max(0.0, float(beyond.max())) / size
    return CriterionResult(desc, bool(ov <= c.limit), ov, c.limit,
                           f"overshoot {100 * ov:.1f} % of a {size:.2f} m step")
