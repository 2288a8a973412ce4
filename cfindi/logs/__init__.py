"""Flight logs: the cfindi format (CSV + JSON sidecar), and readers for cfclient CSV and usdlog.

Writer (link layer, simulator, mock)::

    from cfindi.logs import LogWriter, LogMeta, LogBlock
    meta = LogMeta(source="sim", vehicle={"name": "cf21"}, controller={"name": "indi-fw"},
                   params={"ctrlINDI.g1_p": 0.0066146}, rate_hz=500.0,
                   blocks=[LogBlock("imu", 2.0, ("gyro.x", "gyro.y", "gyro.z"))])
    with LogWriter("flight.csv", ["gyro.x", "gyro.y", "gyro.z"], meta) as w:
        w.append(t, {"gyro.x": gx})          # one row; omitted columns are "not sampled"
        w.append_rows(t_array, X)            # bulk rows (N,), (N, ncol)
        w.add_event(t, "mass_attach", mass_kg=0.005)

Reader (estimators, GUI)::

    from cfindi.logs import read_log
    log = read_log("flight.csv")             # ours, cfclient CSV or usdlog binary, by content
    log.time, log["gyro.x"], log.meta.params, log.uniform(["gyro.x", "acc.z"], 500.0)
"""
from __future__ import annotations

from pathlib import Path

from cfindi.errors import LogFormatError
from cfindi.logs.csvlog import read_csv_log
from cfindi.logs.flightlog import FlightLog
from cfindi.logs.meta import (FORMAT_VERSION, TIME_COLUMN, LogBlock, LogMeta, read_sidecar,
                              sidecar_path)
from cfindi.logs.usdlog import read_usdlog, read_usdlog_events, write_usdlog
from cfindi.logs.writer import LogWriter, write_log


def read_log(path: str | Path, *, event: str | None = None) -> FlightLog:
    """Read any supported flight log, recognised by content (magic byte / CSV header)."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            first = fh.read(1)
    except OSError as exc:
        raise LogFormatError(f"{path}: cannot open log: {exc}") from exc
    if not first:
        raise LogFormatError(f"{path}: empty file")
    if first[0] == 0xBC:
        return read_usdlog(path, event)
    if event is not None:
        raise LogFormatError(f"{path}: --event {event} applies to micro-SD deck logs only; this "
                             f"is a CSV log (one log block per file)")
    return read_csv_log(path)


def merge_logs(logs: "list[FlightLog]") -> FlightLog:
    """Merge logs of different blocks (e.g. one cfclient CSV per log block) on the union of
    their time stamps; a column is NaN (not sampled) in rows of the other logs. The first log's
    metadata is kept, with all blocks and units. The analysis rate (``meta.rate_hz``) is the
    rate of the densest block, not of the union of the time stamps (which is denser than any
    block when the blocks are sampled at different instants); ``meta.extra["rate_note"]`` says
    so. Duplicate column names and logs that do not overlap in time are errors."""
    import copy

    import numpy as np

    if not logs:
        raise LogFormatError("no logs to merge")
    if len(logs) == 1:
        return logs[0]
    names: list[str] = []
    for lg in logs:
        dup = [n for n in lg.names if n in names]
        if dup:
            raise LogFormatError(f"{lg.path}: columns already in another log: {dup}")
        names += lg.names
        if len(lg) < 2:
            raise LogFormatError(f"{lg.path}: fewer than 2 rows, nothing to merge")
    lo = max(float(lg.time[0]) for lg in logs)
    hi = min(float(lg.time[-1]) for lg in logs)
    if hi <= lo:
        spans = ", ".join(f"{lg.path}: {lg.time[0]:.3f}-{lg.time[-1]:.3f} s" for lg in logs)
        raise LogFormatError(f"the logs do not overlap in time (not from one flight?): {spans}")
    t = np.unique(np.concatenate([lg.time for lg in logs]))
    cols = {}
    for lg in logs:
        idx = np.searchsorted(t, lg.time)
        for n in lg.names:
            v = np.full(t.shape, np.nan)
            v[idx] = lg.columns[n]
            cols[n] = v
    rates = [(lg.rate_hz, lg) for lg in logs]
    rate, dense = max(rates, key=lambda r: r[0])
    meta = copy.deepcopy(logs[0].meta)       # the inputs stay as they were
    meta.blocks = [b for lg in logs for b in lg.meta.blocks]
    for lg in logs[1:]:
        meta.units.update(lg.meta.units)
    meta.rate_hz = float(rate)
    meta.extra["rate_note"] = (f"analysis rate {rate:.4g} Hz from the densest block "
                               f"({dense.path.name if dense.path else 'log'}); the union of "
                               f"the {len(logs)} files' time stamps is not used as a rate")
    meta.extra["merged_from"] = [str(lg.path) for lg in logs]
    return FlightLog(t, cols, meta, logs[0].path, logs[0].kind, any(lg.truncated for lg in logs))


def expand_paths(paths: "list[str | Path]") -> list[Path]:
    """Files named by ``paths``; a folder stands for its ``*.csv`` and ``*.bin`` files (sorted).
    LogFormatError for a missing path or an empty folder."""
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            files = sorted(f for f in p.iterdir()
                           if f.is_file() and f.suffix.lower() in (".csv", ".bin"))
            if not files:
                raise LogFormatError(f"{p}: folder holds no .csv or .bin log files")
            out += files
        elif p.exists():
            out.append(p)
        else:
            raise LogFormatError(f"{p}: no such file or folder")
    return out


def read_logs(paths: "list[str | Path]", *, event: str | None = None,
              allow_truncated: bool = False) -> FlightLog:
    """Read one or more logs (files or folders of cfclient CSVs) and merge them on time.
    A micro-SD file without its CRC trailer (cut short) is refused unless ``allow_truncated``."""
    files = expand_paths(paths)
    if not files:
        raise LogFormatError("no log files given")
    logs = [read_log(f, event=event) for f in files]
    for lg in logs:
        if lg.kind == "usdlog" and lg.truncated and not allow_truncated:
            raise LogFormatError(f"{lg.path}: micro-SD log is truncated (no valid CRC-32 "
                                 f"trailer: card pulled or power lost while writing); "
                                 f"--allow-truncated uses its {len(lg)} complete records")
    return merge_logs(logs)


__all__ = ["merge_logs", "expand_paths", "read_logs", "FORMAT_VERSION", "TIME_COLUMN",
           "FlightLog", "LogBlock", "LogMeta",
           "LogWriter",
           "read_csv_log", "read_log", "read_sidecar", "read_usdlog", "read_usdlog_events",
           "sidecar_path", "write_log", "write_usdlog"]
