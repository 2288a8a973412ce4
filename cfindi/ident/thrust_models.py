"""Static thrust maps beyond the linear K_cmd: fitted to thrust-stand data, chosen by CV.

Models of the total thrust T [N] of the four rotors at a common PWM p (0..65535) and battery
voltage V [V] (x = p/65535):

* ``linear``     T = k·x                      (the thesis' eq 3.17 form, through the origin)
* ``quadratic``  T = a·x + b·x²               (rotor thrust ∝ ω², ω roughly ∝ PWM)
* ``voltage``    T = (a + c·V)·x + (b + d·V)·x²  (quadratic in PWM, coefficients linear in the
  battery voltage: a brushed motor's speed follows the motor voltage x·V; a map in x·V alone
  misses by ≈ 10 % on the stand data, this one by ≈ 4 %)

All are linear in their coefficients (least squares). The model is chosen by 5-fold
cross-validated RMS relative error over the fitted range (default 20-80 % of the measured thrust
range, the range a hovering and manoeuvring vehicle uses); every model is reported side by side.
Thrust-stand CSV (IMRCLab crazyflie-system-id): ``weight[g], pwm, vbat[V], rpm1..4, v, i, p``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cfindi import frames
from cfindi.errors import EstimationError, LogFormatError

PWM_MAX = 65535.0
MODELS = ("linear", "quadratic", "voltage")
STAND_COLUMNS = ("weight[g]", "pwm", "vbat[V]")


@dataclass(frozen=True)
class StandData:
    """Thrust-stand rows: total thrust [N], PWM, battery voltage [V]."""

    thrust: np.ndarray
    pwm: np.ndarray
    vbat: np.ndarray
    path: Path | None = None


def read_thrust_stand(path: str | Path) -> StandData:
    """Read a thrust-stand CSV (LogFormatError for missing columns, empty or bad files)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise LogFormatError(f"{path}: cannot read thrust-stand CSV: {exc}") from exc
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if len(lines) < 2:
        raise LogFormatError(f"{path}: empty thrust-stand file (no data rows)")
    head = [h.strip() for h in lines[0].split(",")]
    missing = [c for c in STAND_COLUMNS if c not in head]
    if missing:
        raise LogFormatError(f"{path}: not a thrust-stand CSV, missing columns {missing} "
                             f"(need {', '.join(STAND_COLUMNS)})")
    idx = [head.index(c) for c in STAND_COLUMNS]
    rows = []
    for k, ln in enumerate(lines[1:], start=2):
        parts = ln.split(",")
        try:
            rows.append([float(parts[i]) for i in idx])
        except (ValueError, IndexError) as exc:
            raise LogFormatError(f"{path}: line {k}: bad value ({exc})") from exc
    a = np.asarray(rows)
    if not np.all(np.isfinite(a)):
        raise LogFormatError(f"{path}: non-finite values")
    return StandData(frames.grams_force_to_newton(a[:, 0]), a[:, 1], a[:, 2], path)


def looks_like_thrust_stand(path: str | Path) -> bool:
    """True if the file's header has the thrust-stand columns."""
    try:
        with open(path, encoding="utf-8") as fh:
            head = fh.readline()
    except (OSError, UnicodeDecodeError):
        return False
    return all(c in head for c in STAND_COLUMNS)


def _design(model: str, pwm: np.ndarray, vbat: np.ndarray) -> np.ndarray:
    x = np.asarray(pwm, dtype=float) / PWM_MAX
    if model == "linear":
        return x[:, None]
    if model == "quadratic":
        return np.column_stack([x, x * x])
    if model == "voltage":
        v = np.asarray(vbat, dtype=float)
        return np.column_stack([x, x * x, x * v, x * x * v])
    raise EstimationError(f"unknown thrust model {model!r} ({', '.join(MODELS)})")


@dataclass
class ThrustModel:
    """One fitted model: coefficients, RMS relative error in-sample and cross-validated."""

    name: str
    coef: np.ndarray
    rms_rel: float
    cv_rms_rel: float

    def thrust(self, pwm, vbat) -> np.ndarray:
        """Total thrust [N] at ``pwm`` and battery ``vbat`` [V]."""
        p = np.atleast_1d(np.asarray(pwm, dtype=float))
        v = np.broadcast_to(np.asarray(vbat, dtype=float), p.shape)
        return _design(self.name, p, v) @ self.coef

    def hover_pwm(self, mass_kg: float, vbat: float, g: float = 9.81) -> float:
        """PWM at which the thrust equals m·g at battery voltage ``vbat`` (NaN if unreachable)."""
        target = mass_kg * g
        c = self.coef
        if self.name == "linear":
            x = target / c[0]
        else:
            a, b = (c[0], c[1]) if self.name == "quadratic" else \
                (c[0] + c[2] * vbat, c[1] + c[3] * vbat)
            disc = a * a + 4 * b * target
            if disc < 0:
                return float("nan")
            x = (-a + math.sqrt(disc)) / (2 * b) if b != 0 else target / a
        return float(x * PWM_MAX) if 0 < x <= 1.0 else float("nan")

    def to_dict(self) -> dict:
        return {"model": self.name, "coef": [float(c) for c in self.coef],
                "rms_rel_error": self.rms_rel, "cv_rms_rel_error": self.cv_rms_rel}


@dataclass
class ThrustMapChoice:
    """All models side by side and the one chosen by cross-validation."""

    models: dict[str, ThrustModel]
    chosen: str
    range_n: tuple[float, float]
    n: int
    criterion: str = "5-fold cross-validated RMS relative error"
    notes: list[str] = field(default_factory=list)

    @property
    def best(self) -> ThrustModel:
        return self.models[self.chosen]

    def to_dict(self) -> dict:
        return {"estimator": "thrust-map (static)", "criterion": self.criterion,
                "chosen": self.chosen, "thrust_range_N": list(self.range_n), "n": self.n,
                "models": {k: m.to_dict() for k, m in self.models.items()}}


def _rel_rms(y: np.ndarray, yhat: np.ndarray) -> float:
    return float(np.sqrt(np.mean(((yhat - y) / y) ** 2)))


def fit_thrust_models(data: StandData, *, frac: tuple[float, float] = (0.2, 0.8),
                      folds: int = 5, seed: int = 0) -> ThrustMapChoice:
    """Fit every model on the rows inside ``frac`` of the measured thrust range; choose by CV.
    Relative least squares (rows weighted by 1/T), so every thrust level counts alike."""
    T = data.thrust
    lo = float(T.min() + frac[0] * (T.max() - T.min()))
    hi = float(T.min() + frac[1] * (T.max() - T.min()))
    m = (T >= lo) & (T <= hi) & (data.pwm > 0) & (T > 0)
    if m.sum() < 10:
        raise EstimationError(f"{data.path or 'thrust-stand data'}: only {int(m.sum())} rows in "
                              f"{frac[0]:.0%}-{frac[1]:.0%} of the thrust range; need 10")
    y, p, v = T[m], data.pwm[m], data.vbat[m]
    rng = np.random.default_rng(seed)
    fold = rng.permutation(y.size) % folds
    out = {}
    for name in MODELS:
        X = _design(name, p, v) / y[:, None]
        coef, *_ = np.linalg.lstsq(X, np.ones_like(y), rcond=None)
        pred = np.empty_like(y)
        for f in range(folds):
            tr = fold != f
            c, *_ = np.linalg.lstsq(X[tr], np.ones(int(tr.sum())), rcond=None)
            pred[~tr] = _design(name, p[~tr], v[~tr]) @ c
        out[name] = ThrustModel(name, coef, _rel_rms(y, _design(name, p, v) @ coef),
                                _rel_rms(y, pred))
    chosen = min(out, key=lambda k: out[k].cv_rms_rel)
    return ThrustMapChoice(out, chosen, (lo, hi), int(y.size))


def repeat_spread(data: StandData, frac: tuple[float, float] = (0.2, 0.8)) -> float:
    """RMS relative spread of repeated measurements at one PWM (about the per-PWM mean) over
    the fitted range: the floor no static map can beat."""
    T = data.thrust
    lo = T.min() + frac[0] * (T.max() - T.min())
    hi = T.min() + frac[1] * (T.max() - T.min())
    m = (T >= lo) & (T <= hi) & (T > 0)
    rel = []
    for p in np.unique(data.pwm[m]):
        y = T[m][data.pwm[m] == p]
        if y.size > 1:
            rel += list((y - y.mean()) / y.mean())
    return float(np.sqrt(np.mean(np.square(rel)))) if rel else float("nan")
