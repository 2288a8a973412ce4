"""Readers for CSV flight logs: ours (``time`` [s] first) and cfclient's log-to-file CSV.

cfclient (``cfclient/utils/logdatawriter.py``) writes one file per log block, named
``<block>-<YYYYmmddTHH-MM-SS>.csv``, header ``Timestamp,<var>,<var>...``, one row per received
log packet; ``Timestamp`` is the firmware tick in milliseconds. It is read as is; time becomes
``Timestamp / 1000`` [s] (seconds since firmware boot).
"""
from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from cfindi.errors import LogFormatError
from cfindi.logs.flightlog import FlightLog, check_time
from cfindi.logs.meta import TIME_COLUMN, LogBlock, LogMeta, read_sidecar, sidecar_path

CFCLIENT_TIME = "Timestamp"


def _parse_rows(text: str, ncol: int, where: str) -> tuple[np.ndarray, bool]:
    """Parse CSV data lines into an (N, ncol) float array; empty cell -> NaN.

    A last line without newline or with too few fields is the partial row of a killed writer:
    it is dropped and ``truncated`` is returned True. A bad line anywhere else is an error.
    """
    truncated = False
    if text and not text.endswith("\n"):
        cut = text.rfind("\n")
        text = text[:cut + 1] if cut >= 0 else ""
        truncated = True
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if lines and lines[-1].count(",") != ncol - 1:
        lines.pop()
        truncated = True
    for i, ln in enumerate(lines):
        if ln.count(",") != ncol - 1:
            raise LogFormatError(f"{where}: data line {i + 2} has {ln.count(',') + 1} fields, "
                                 f"header has {ncol}")
    if not lines:
        return np.zeros((0, ncol)), truncated
    body = "\n".join(lines) + "\n"
    if body.startswith(","):
        body = "nan" + body
    # empty cell = not sampled -> NaN (str.replace is ~10x faster than a regex on 40 MB);
    # two passes handle runs of empty cells, then empty last cells and empty first cells
    body = body.replace(",,", ",nan,").replace(",,", ",nan,").replace(",\n", ",nan\n")
    body = body.replace("\n,", "\nnan,")
    try:
        arr = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, dtype=float)
    except ValueError as exc:
        raise LogFormatError(f"{where}: non-numeric value in the data: {exc}") from exc
    return arr, truncated


def read_csv_log(path: str | Path) -> FlightLog:
    """Read our CSV (with its sidecar if present) or a cfclient log-to-file CSV."""
    path = Path(path)
    try:
        raw = path.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise LogFormatError(f"{path}: cannot read CSV log: {exc}") from exc
    if not raw.strip():
        raise LogFormatError(f"{path}: empty file")
    nl = raw.find("\n")
    if nl < 0:
        raise LogFormatError(f"{path}: only a header line, no data")
    header = [h.strip() for h in raw[:nl].strip("\r").split(",")]
    if not header or header[0] not in (TIME_COLUMN, CFCLIENT_TIME):
        raise LogFormatError(f"{path}: first column must be '{TIME_COLUMN}' (cfindi log) or "
                             f"'{CFCLIENT_TIME}' (cfclient log), found {header[0]!r}")
    if len(set(header)) != len(header):
        raise LogFormatError(f"{path}: duplicate column names in the header")
    data, truncated = _parse_rows(raw[nl + 1:].replace("\r", ""), len(header), str(path))
    kind = "cfindi" if header[0] == TIME_COLUMN else "cfclient"
    t = data[:, 0] / (1.0 if kind == "cfindi" else 1000.0)
    check_time(t, str(path))
    cols = {h: data[:, i + 1] for i, h in enumerate(header[1:])}
    meta = LogMeta(source="cfclient" if kind == "cfclient" else "unknown")
    side = sidecar_path(path)
    if kind == "cfindi" and side.exists():
        d = read_sidecar(side)
        meta = LogMeta.from_dict(d)
        if not d.get("complete", False):
            truncated = True
    elif kind == "cfclient":
        stem = path.stem
        block = re.sub(r"-\d{8}T\d{2}-\d{2}-\d{2}$", "", stem)
        period = float(np.median(np.diff(data[:, 0]))) if len(t) > 1 else 0.0
        meta.blocks = [LogBlock(block, period, tuple(header[1:]))]
        meta.extra["time_origin"] = "firmware boot (cfclient Timestamp / 1000)"
        from cfindi.logs.writer import default_units

        meta.units = default_units(header[1:])
    meta.units.setdefault(TIME_COLUMN, "s")
    return FlightLog(t, cols, meta, path, kind, truncated)
