"""Sidecar metadata of a cfindi flight log (what the CSV cannot hold).

A log ``NAME.csv`` has a sidecar ``NAME.json`` (same stem) with:

* ``format`` = ``"cfindi-log"`` and ``format_version`` (:data:`FORMAT_VERSION`);
* ``source`` (``sim`` | ``mock`` | ``crazyflie`` | ``cfclient`` | ``usdlog``), ``firmware``
  (version string),
  ``cfindi_version``, ``created_utc``;
* ``vehicle`` (name and, for simulated flights, the physical parameters in force), ``controller``
  (name/form), ``params`` (every firmware parameter value in force, keys are firmware names);
* ``blocks`` (log block layout: name, period [ms], variables), ``rate_hz`` (nominal row rate);
* ``columns`` (CSV header order) and ``units`` (column -> unit string; firmware units, e.g.
  deg/s for
  ``gyro.x``);
* ``events`` (time-stamped happenings: disturbance steps, manoeuvre segments, ...);
* ``truth`` (simulated flights only: true values the estimators should recover);
* ``complete`` (False while writing; True after a clean close), ``n_samples``, ``t_end`` [s].

Every field is optional for readers except ``format``; unknown fields are preserved.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from cfindi.errors import LogFormatError

FORMAT_NAME = "cfindi-log"
#: Bump on an incompatible change of the CSV or sidecar layout.
FORMAT_VERSION = 1
#: Name of the time column [s] of our CSV (first column).
TIME_COLUMN = "time"


@dataclass(frozen=True)
class LogBlock:
    """One firmware log block: ``period_ms`` between samples, ``variables`` firmware names."""

    name: str
    period_ms: float
    variables: tuple[str, ...]


@dataclass
class LogMeta:
    """Everything the sidecar records; see the module docstring for the meaning of each field."""

    source: str = "unknown"
    vehicle: dict[str, Any] = field(default_factory=dict)
    controller: dict[str, Any] = field(default_factory=dict)
    params: dict[str, float | int] = field(default_factory=dict)
    blocks: list[LogBlock] = field(default_factory=list)
    rate_hz: float | None = None
    units: dict[str, str] = field(default_factory=dict)
    firmware: str = ""
    events: list[dict[str, Any]] = field(default_factory=list)
    truth: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self, columns: list[str] | None = None, *, complete: bool = False,
                n_samples: int = 0, t_end: float | None = None) -> dict[str, Any]:
        """JSON-ready dictionary of the sidecar (adds format, versions, timestamps)."""
        from cfindi import __version__

        d = asdict(self)
        d["blocks"] = [{"name": b.name, "period_ms": b.period_ms, "variables": list(b.variables)}
                       for b in self.blocks]
        d.update(format=FORMAT_NAME, format_version=FORMAT_VERSION, cfindi_version=__version__,
                 created_utc=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                 columns=list(columns or []), complete=complete, n_samples=n_samples, t_end=t_end)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LogMeta:
        """Inverse of :meth:`to_dict` (format fields are dropped, unknown ones go to ``extra``)."""
        known = {"source", "vehicle", "controller", "params", "blocks", "rate_hz", "units",
                 "firmware", "events", "truth", "extra"}
        book = {"format", "format_version", "cfindi_version", "created_utc", "columns",
                "complete", "n_samples", "t_end"}
        kw = {k: v for k, v in d.items() if k in known}
        kw["blocks"] = [LogBlock(b["name"], float(b.get("period_ms", 0.0)),
                                 tuple(b.get("variables", ()))) for b in d.get("blocks", [])]
        extra = dict(kw.get("extra") or {})
        extra.update({k: v for k, v in d.items() if k not in known and k not in book})
        kw["extra"] = extra
        return cls(**kw)


def sidecar_path(csv_path: str | Path) -> Path:
    """Sidecar path of a log CSV: same directory and stem, suffix ``.json``."""
    p = Path(csv_path)
    return p.with_suffix(".json")


def write_sidecar(path: str | Path, data: dict[str, Any]) -> None:
    """Write ``data`` as JSON atomically (temp file + fsync + rename): never a half-written file."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=1, default=_json_default, allow_nan=True)
        fh.write("\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def read_sidecar(path: str | Path) -> dict[str, Any]:
    """Read a sidecar; raises LogFormatError if it is not a cfindi sidecar."""
    path = Path(path)
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise LogFormatError(f"{path}: cannot read log sidecar: {exc}") from exc
    if not isinstance(d, dict) or d.get("format") != FORMAT_NAME:
        raise LogFormatError(f"{path}: not a {FORMAT_NAME} sidecar (field 'format' missing)")
    if int(d.get("format_version", 0)) > FORMAT_VERSION:
        raise LogFormatError(f"{path}: sidecar format_version {d['format_version']} is newer "
                             f"than this cfindi understands ({FORMAT_VERSION})")
    return d


def _json_default(obj: Any) -> Any:
    try:
        import numpy as np

        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, np.ndarray):
            return obj.tolist()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(obj, (set, tuple)):
        return list(obj)
    if hasattr(obj, "__dataclass_fields__"):
        return asdict(obj)
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
