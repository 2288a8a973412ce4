"""Identified parameters as a TOML file the link layer can upload.

Layout::

    [meta]                      # provenance: when, from which logs, by which estimators
    [params]                    # uploadable: keys are firmware parameter names, values numbers
    "ctrlINDI.g1_p" = 0.0071
    [ci95]                      # 95 % half-widths of the values above (same keys)
    [not_uploadable]            # firmware compile-time constants (e.g. K_thr), for information

Writing merges into an existing file (so ``estimate actuator`` then ``estimate effectiveness``
accumulate into one file); :func:`read_params` returns the ``[params]`` table.
"""
from __future__ import annotations

import datetime as _dt
import math
import os
import sys
from pathlib import Path
from typing import Any

from cfindi.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        f = float(v)
        if not math.isfinite(f):
            raise ConfigError(f"refusing to write a non-finite parameter value {v!r}")
        return repr(int(v)) if isinstance(v, int) else repr(f)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    s = str(v).replace("\\", "\\\\").replace('"', '\\"')
    return f'"{s}"'


def _table(name: str, d: dict[str, Any]) -> str:
    lines = [f"[{name}]"]
    lines += [f'"{k}" = {_fmt(v)}' for k, v in sorted(d.items())]
    return "\n".join(lines) + "\n"


def load(path: str | Path) -> dict[str, dict[str, Any]]:
    """All tables of a parameter file (ConfigError if unreadable)."""
    try:
        with open(path, "rb") as fh:
            d = tomllib.load(fh)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read parameter file: {exc}") from exc
    return d


def read_params(path: str | Path) -> dict[str, float]:
    """The uploadable ``[params]`` table (firmware name -> value)."""
    d = load(path)
    p = d.get("params")
    if not isinstance(p, dict):
        raise ConfigError(f"{path}: no [params] table")
    for k, v in p.items():
        if not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise ConfigError(f"{path}: parameter {k!r} has a non-numeric value {v!r}")
    return {k: v for k, v in p.items()}


def write_params(path: str | Path, params: dict[str, float], *,
                 ci95: dict[str, float] | None = None,
                 not_uploadable: dict[str, float] | None = None, source: str = "",
                 estimator: str = "", merge: bool = True,
                 remove: list[str] | tuple[str, ...] = (),
                 extra_tables: dict[str, dict[str, Any]] | None = None) -> Path:
    """Write (merging with an existing file) identified parameters; atomic replace.

    ``remove``: names the latest estimate flagged unidentifiable; an older value of them is
    taken out of ``[params]`` (so an upload never uses a value the newest log contradicts) and
    listed in ``[meta] removed_unidentifiable``. ``extra_tables``: further information-only tables
    (e.g. ``thrust_map``), replaced as a whole."""
    path = Path(path)
    old: dict[str, dict[str, Any]] = load(path) if (merge and path.exists()) else {}
    for k in params:
        if "." not in k:
            raise ConfigError(f"parameter name {k!r} is not a firmware name (group.name)")
    meta = dict(old.get("meta", {}))
    est = list(meta.get("estimators", []))
    if estimator and estimator not in est:
        est.append(estimator)
    logs = list(meta.get("logs", []))
    if source and source not in logs:
        logs.append(source)
    meta.update(updated_utc=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                estimators=est, logs=logs, generator="cfindi estimate")
    new_params = {k: v for k, v in {**old.get("params", {}), **params}.items()
                  if k not in remove or k in params}
    new_ci = {k: v for k, v in {**old.get("ci95", {}), **(ci95 or {})}.items()
              if k in new_params}
    if remove:
        meta["removed_unidentifiable"] = sorted(set(meta.get("removed_unidentifiable", []))
                                                | set(remove))
    tables = {"meta": meta, "params": new_params, "ci95": new_ci,
              "not_uploadable": {**old.get("not_uploadable", {}), **(not_uploadable or {})}}
    for name, tab in old.items():
        if name not in tables:
            tables[name] = tab
    for name, tab in (extra_tables or {}).items():
        tables[name] = tab
    text = ("# cfindi identified parameters. [params] keys are firmware parameter names and can\n"
            "# be uploaded as is; [ci95] holds 95 % half-widths; [not_uploadable] are firmware\n"
            "# compile-time constants, for information only.\n\n")
    text += "\n".join(_table(k, v) for k, v in tables.items() if v or k == "params")
    tmp = path.with_name(path.name + ".tmp")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path
