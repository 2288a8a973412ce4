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
    return read_csv_log(path)


def merge_logs(logs: "list[FlightLog]") -> FlightLog:
    """Merge logs of different blocks (e.g. one cfclient CSV per log block) on the union of
    their time stamps; a column is NaN (not sampled) in rows of the other logs. The first log's
    metadata is kept, with all blocks and units. Duplicate column names are an error."""
    import numpy as np

    if not logs:
        raise LogFormatError("no logs to merge")
    names: list[str] = []
    for lg in logs:
        dup = [n for n in lg.names if n in names]
        if dup:
            raise LogFormatError(f"{lg.path}: columns already in another log: {dup}")
        names += lg.names
    t = np.unique(np.concatenate([lg.time for lg in logs]))
    cols = {}
    for lg in logs:
        idx = np.searchsorted(t, lg.time)
        for n in lg.names:
            v = np.full(t.shape, np.nan)
            v[idx] = lg.columns[n]
            cols[n] = v
    import copy

    meta = copy.deepcopy(logs[0].meta)       # the inputs stay as they were
    meta.blocks = [b for lg in logs for b in lg.meta.blocks]
    for lg in logs[1:]:
        meta.units.update(lg.meta.units)
    meta.rate_hz = None
    return FlightLog(t, cols, meta, logs[0].path, logs[0].kind, any(lg.truncated for lg in logs))


__all__ = ["merge_logs", "FORMAT_VERSION", "TIME_COLUMN", "FlightLog", "LogBlock", "LogMeta",
           "LogWriter",
           "read_csv_log", "read_log", "read_sidecar", "read_usdlog", "read_usdlog_events",
           "sidecar_path", "write_log", "write_usdlog"]
