"""Reader (and a writer, for tests and replay) of the Crazyflie micro-SD deck binary log.

Format as documented by the firmware's decoder ``tools/usdlog/cfusdlog.py`` (read, not copied):

* byte 0: magic ``0xBC``; then ``uint16 version`` (1 or 2) and ``uint16 n_event_types``;
* per event type: ``uint16 id``, event name (NUL-terminated), ``uint16 n_vars``, then per variable a
  NUL-terminated ``"<group.name>(<c>)"`` where ``<c>`` is the Python ``struct`` code of its type;
* records until the trailer: ``uint16 id`` and a timestamp (version 1: ``uint32`` milliseconds;
  version 2: ``uint64`` microseconds), then the event's variables packed little-endian;
* trailer: ``uint32`` CRC-32 (zlib) of every byte before it.

All multi-byte fields are little-endian. A file cut short (card pulled, power lost) has no valid
CRC and may end in a partial record: :func:`read_usdlog_events` decodes every complete record and
reports ``truncated``; ``strict=True`` raises instead.
"""
from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfindi.errors import LogFormatError
from cfindi.fw.ident_names import USD_FIXED_EVENT as FIXED_EVENT
from cfindi.logs.flightlog import FlightLog, check_time
from cfindi.logs.meta import LogBlock, LogMeta

MAGIC = 0xBC
_VALID_TYPES = set("bBhHiIqQfde?c")


@dataclass
class UsdEvents:
    """Decoded micro-SD log: ``data[event][var]`` arrays, plus ``timestamp`` [s] per event."""

    version: int
    data: dict[str, dict[str, np.ndarray]]
    types: dict[str, dict[str, str]]
    crc_ok: bool
    truncated: bool


def _cstr(buf: bytes, i: int, where: str) -> tuple[str, int]:
    j = buf.find(b"\x00", i)
    if j < 0:
        raise LogFormatError(f"{where}: header string not terminated at byte {i}")
    try:
        return buf[i:j].decode("utf-8"), j + 1
    except UnicodeDecodeError as exc:
        raise LogFormatError(f"{where}: header string is not UTF-8 at byte {i}") from exc


def read_usdlog_events(path: str | Path, *, strict: bool = False) -> UsdEvents:
    """Decode every event of a micro-SD log file (timestamps converted to seconds)."""
    path = Path(path)
    where = str(path)
    try:
        buf = path.read_bytes()
    except OSError as exc:
        raise LogFormatError(f"{where}: cannot read: {exc}") from exc
    if len(buf) < 5 or buf[0] != MAGIC:
        raise LogFormatError(f"{where}: not a micro-SD deck log (magic byte 0xBC missing)")
    version, n_types = struct.unpack_from("<HH", buf, 1)
    if version not in (1, 2):
        raise LogFormatError(f"{where}: unsupported micro-SD log version {version}")
    crc_ok = len(buf) >= 9 and \
        zlib.crc32(buf[:-4]) == struct.unpack_from("<I", buf, len(buf) - 4)[0]
    if strict and not crc_ok:
        raise LogFormatError(f"{where}: CRC-32 mismatch (file truncated or corrupted)")
    i = 5
    layouts: dict[int, tuple[str, list[str], struct.Struct]] = {}
    types: dict[str, dict[str, str]] = {}
    for _ in range(n_types):
        if i + 2 > len(buf):
            raise LogFormatError(f"{where}: header ends inside the event table")
        (eid,), i = struct.unpack_from("<H", buf, i), i + 2
        name, i = _cstr(buf, i, where)
        (nvar,), i = struct.unpack_from("<H", buf, i), i + 2
        names, codes = [], []
        for _ in range(nvar):
            spec, i = _cstr(buf, i, where)
            if len(spec) < 4 or spec[-3] != "(" or spec[-1] != ")" or spec[-2] not in _VALID_TYPES:
                raise LogFormatError(f"{where}: bad variable spec {spec!r} in event {name!r}")
            names.append(spec[:-3])
            codes.append(spec[-2])
        layouts[eid] = (name, names, struct.Struct("<" + "".join(codes)))
        types[name] = dict(zip(names, codes))
    head = struct.Struct("<HI" if version == 1 else "<HQ")
    tscale = 1e-3 if version == 1 else 1e-6
    end = len(buf) - 4 if crc_ok else len(buf)
    rows: dict[int, list[tuple]] = {eid: [] for eid in layouts}
    stamps: dict[int, list[float]] = {eid: [] for eid in layouts}
    truncated = not crc_ok
    while i < end:
        if i + head.size > end:
            truncated = True
            break
        eid, ts = head.unpack_from(buf, i)
        if eid not in layouts:
            if crc_ok or strict:
                raise LogFormatError(f"{where}: unknown event id {eid} at byte {i}")
            truncated = True  # garbage tail of an unfinished file
            break
        body = layouts[eid][2]
        if i + head.size + body.size > end:
            truncated = True
            break
        rows[eid].append(body.unpack_from(buf, i + head.size))
        stamps[eid].append(ts * tscale)
        i += head.size + body.size
    if truncated and strict:
        raise LogFormatError(f"{where}: file ends in a partial record")
    data: dict[str, dict[str, np.ndarray]] = {}
    for eid, (name, names, _) in layouts.items():
        arr = np.asarray(rows[eid], dtype=float).reshape(len(rows[eid]), len(names))
        d = {"timestamp": np.asarray(stamps[eid], dtype=float)}
        d.update({n: arr[:, k] for k, n in enumerate(names)})
        data[name] = d
    return UsdEvents(version, data, types, crc_ok, truncated)


def _event_info(d: dict[str, np.ndarray]) -> dict:
    """Records, median rate [Hz] and variables of one decoded event (asynchronous events such
    as ``estPose`` arrive at their source's rate)."""
    t = d["timestamp"]
    dt = np.diff(t)
    rate = float(1.0 / np.median(dt)) if dt.size and np.median(dt) > 0 else float("nan")
    return {"records": int(t.size), "rate_hz": rate,
            "duration_s": float(t[-1] - t[0]) if t.size > 1 else 0.0,
            "variables": [k for k in d if k != "timestamp"]}


def read_usdlog(path: str | Path, event: str | None = None, *, strict: bool = False) -> FlightLog:
    """Read one event type of a micro-SD log as a FlightLog (default: the one with most records,
    usually ``fixedFrequency``). Time is the firmware timestamp in seconds."""
    ev = read_usdlog_events(path, strict=strict)
    nonempty = {k: v for k, v in ev.data.items() if v["timestamp"].size}
    if not nonempty:
        raise LogFormatError(f"{path}: micro-SD log holds no records")
    chosen = "given"
    if event is None and FIXED_EVENT in nonempty:
        event, chosen = FIXED_EVENT, "the fixed-frequency event"
    elif event is None:
        event = max(nonempty, key=lambda k: nonempty[k]["timestamp"].size)
        chosen = "most records"
    if event not in ev.data:
        raise LogFormatError(f"{path}: no event {event!r}; events: {sorted(ev.data)} "
                             f"(choose one with --event NAME)")
    d = ev.data[event]
    t = d["timestamp"]
    check_time(t, f"{path} [{event}]")
    cols = {k: v for k, v in d.items() if k != "timestamp"}
    period = float(np.median(np.diff(t)) * 1e3) if t.size > 1 else 0.0
    from cfindi.logs.writer import default_units

    meta = LogMeta(source="usdlog", blocks=[LogBlock(event, period, tuple(cols))],
                   units={"time": "s", **default_units(list(cols))},
                   extra={"usd_version": ev.version, "crc_ok": ev.crc_ok,
                          "usd_events": {k: int(v["timestamp"].size) for k, v in ev.data.items()},
                          "usd_event_info": {k: _event_info(v) for k, v in ev.data.items()},
                          "types": ev.types[event], "event": event, "event_chosen": chosen,
                          "time_origin": "firmware boot (usdlog timestamp)"})
    return FlightLog(t, cols, meta, Path(path), "usdlog", ev.truncated)


def write_usdlog(path: str | Path, events: dict[str, tuple[Sequence[tuple[str, str]],
                                                          np.ndarray, np.ndarray]],
                 *, version: int = 2, ids: dict[str, int] | None = None) -> Path:
    """Write a micro-SD log: ``events[name] = (vars, t, X)`` with ``vars`` a list of
    ``(firmware name, struct code)``, ``t`` (N,) seconds and ``X`` (N, n_vars). Records of all
    events are interleaved in time order, as the deck writes them; a CRC-32 trailer is appended."""
    if version not in (1, 2):
        raise LogFormatError(f"unsupported micro-SD log version {version}")
    out = bytearray([MAGIC])
    out += struct.pack("<HH", version, len(events))
    recs: list[tuple[float, int, bytes]] = []
    head = struct.Struct("<HI" if version == 1 else "<HQ")
    scale = 1e3 if version == 1 else 1e6
    for k, (name, (vars_, t, X)) in enumerate(events.items()):
        eid = (ids or {}).get(name, k + 1)
        codes = "".join(c for _, c in vars_)
        if any(c not in _VALID_TYPES for c in codes):
            raise LogFormatError(f"bad struct codes {codes!r} for event {name!r}")
        out += struct.pack("<H", eid) + name.encode() + b"\x00" + struct.pack("<H", len(vars_))
        for vn, c in vars_:
            out += f"{vn}({c})".encode() + b"\x00"
        body = struct.Struct("<" + codes)
        X = np.asarray(X).reshape(len(t), len(vars_))
        ints = [c not in "fde" for c in codes]
        for ti, row in zip(np.asarray(t, dtype=float), X):
            vals = [int(round(v)) if isint else float(v) for v, isint in zip(row, ints)]
            recs.append((ti, eid, head.pack(eid, int(round(ti * scale))) + body.pack(*vals)))
    recs.sort(key=lambda r: (r[0], r[1]))
    for _, _, b in recs:
        out += b
    out += struct.pack("<I", zlib.crc32(bytes(out)))
    Path(path).write_bytes(bytes(out))
    return Path(path)
