"""Streaming micro-SD deck log writer (for the mock): firmware file format, ``config.txt``,
dropped-record runs.

File format: as :mod:`cfindi.logs.usdlog` reads it (the firmware decoder ``cfusdlog.py``):
header (magic 0xBC, version 2, event table with ``name(type)`` variable specs), then records
``uint16 event id, uint64 timestamp [µs]`` + the values packed little-endian in their firmware
types, then a CRC-32 trailer written when logging stops. A writer that is never closed leaves a
file without trailer, as a deck that lost power does.

``config.txt`` (the deck's configuration file, read when logging starts; layout as parsed by
the firmware's src/deck/drivers/src/usddeck.c: ``#`` starts a comment, whitespace is
stripped)::

    1          # version
    4096       # buffer size in bytes
    log        # file name (the deck appends 00, 01, ...)
    0          # enable on startup (0/1)
    on:fixedFrequency
    500        # frequency
    1          # mode (0: disabled, 1: synchronous stabilizer, 2: asynchronous)
    gyro.x
    ...
    on:estPose # an event trigger: no frequency/mode lines, only its variables
    locSrv.x
    ...

At most 20 variables per event and 20 events (usddeck.c skips the rest; here a ConfigError).
In the binary header the fixed-frequency event has id 0xFFFF; an event trigger has its
firmware build's trigger id (here numbered from 0 in config order — decoders use the table).

Dropped records: when the deck's buffer overflows it loses a run of consecutive records; the
writer drops runs of ``drop_run`` records at ``drops_per_min`` runs per minute (seeded); an
event record that arrives during a run is lost too.
"""
from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cfindi.errors import ConfigError, LogFormatError
from cfindi.fw import ident_names as FN
from cfindi.fw import link_names as LN
from cfindi.fw import toc as fwtoc
from cfindi.logs.usdlog import MAGIC, _VALID_TYPES

#: firmware C type -> struct code
CTYPE_CODES = {"uint8_t": "B", "uint16_t": "H", "uint32_t": "I", "int8_t": "b",
               "int16_t": "h", "int32_t": "i", "float": "f"}
_RANGE = {"B": (0, 255), "H": (0, 65535), "I": (0, 2**32 - 1), "b": (-128, 127),
          "h": (-32768, 32767), "i": (-2**31, 2**31 - 1)}
#: types of deck/driver variables the general TOC does not list
_EXTRA_TYPES = {**{n: "uint32_t" for n in FN.PWM}, **{n: "uint16_t" for n in FN.RPM},
                **{n: "float" for n in FN.LOC_SRV}}
#: event triggers this writer can record (their variables come from the config)
TRIGGER_EVENTS = (FN.USD_POSE_EVENT,)


def firmware_type(name: str) -> str:
    """The firmware C type of a log variable (ConfigError if unknown)."""
    if name in _EXTRA_TYPES:
        return _EXTRA_TYPES[name]
    for spec in fwtoc.LOG_VARS:
        if spec.name == name:
            return spec.ctype
    raise ConfigError(f"unknown log variable {name!r} for a micro-SD log")


@dataclass(frozen=True)
class UsdConfig:
    """The deck's configuration: the fixed-frequency event, event triggers after it, plus the
    drop model and buffer size."""

    variables: tuple[str, ...]
    event: str = FN.USD_FIXED_EVENT
    frequency_hz: float = 500.0
    mode: int = 1
    buffer_bytes: int = 4096
    filename: str = "log"
    enable_on_startup: int = 1
    drops_per_min: float = 4.0
    drop_run: tuple[int, int] = (5, 7)
    seed: int = 0
    #: asynchronous event triggers after the fixed-frequency block: (event name, variables)
    triggers: tuple[tuple[str, tuple[str, ...]], ...] = ()

    def validate(self) -> UsdConfig:
        if self.mode not in (0, 1, 2):
            raise ConfigError(f"micro-SD mode {self.mode}: 0 disabled, 1 synchronous, 2 async")
        if not (0 < self.frequency_hz <= 1000):
            raise ConfigError(f"micro-SD frequency {self.frequency_hz} Hz: use (0, 1000]")
        if not self.variables:
            raise ConfigError("micro-SD config without variables")
        if 1 + len(self.triggers) > FN.USD_MAX_EVENTS:
            raise ConfigError(f"micro-SD config with {1 + len(self.triggers)} events: the deck "
                              f"keeps at most {FN.USD_MAX_EVENTS}")
        for ev, names in ((self.event, self.variables),) + self.triggers:
            if ev != FN.USD_FIXED_EVENT and ev not in TRIGGER_EVENTS:
                raise ConfigError(f"micro-SD event {ev!r}: known are {FN.USD_FIXED_EVENT} and "
                                  f"the triggers {', '.join(TRIGGER_EVENTS)}")
            if not names:
                raise ConfigError(f"micro-SD event {ev} without variables")
            if len(names) > FN.USD_MAX_VARS_PER_EVENT:
                raise ConfigError(f"micro-SD event {ev} with {len(names)} variables: the deck "
                                  f"logs at most {FN.USD_MAX_VARS_PER_EVENT} per event "
                                  f"(usddeck.c skips the rest)")
            for n in names:
                firmware_type(n)
        if self.event != FN.USD_FIXED_EVENT:
            raise ConfigError(f"micro-SD config: the first event must be {FN.USD_FIXED_EVENT}")
        if self.drops_per_min < 0 or not (1 <= self.drop_run[0] <= self.drop_run[1]):
            raise ConfigError("micro-SD drops: drops_per_min >= 0 and 1 <= run lengths")
        return self

    def config_txt(self) -> str:
        """The deck's ``config.txt`` for this configuration."""
        lines = ["1          # version", f"{self.buffer_bytes:<10d} # buffer size in bytes",
                 f"{self.filename:<10s} # file name",
                 f"{self.enable_on_startup:<10d} # enable on startup (0/1)",
                 f"on:{self.event}", f"{int(self.frequency_hz):<10d} # frequency",
                 f"{self.mode:<10d} # mode (0: disabled, 1: synchronous stabilizer, "
                 f"2: asynchronous)"]
        lines += list(self.variables)
        for ev, names in self.triggers:
            lines += [f"on:{ev}"] + list(names)
        return "\n".join(lines) + "\n"

    @property
    def events(self) -> dict[str, tuple[str, ...]]:
        """Every event's variables, fixed-frequency first (the header's order)."""
        return {self.event: self.variables, **dict(self.triggers)}


def parse_config_txt(text: str) -> UsdConfig:
    """Read a deck ``config.txt`` (the fixed-frequency event and any event triggers after
    it); LogFormatError for a malformed file."""
    rows = [ln.split("#", 1)[0].strip() for ln in text.splitlines()]
    rows = [r for r in rows if r]
    try:
        if rows[0] != "1":
            raise LogFormatError(f"config.txt version {rows[0]!r}: only version 1 is known")
        buf, name, enable = int(rows[1]), rows[2], int(rows[3])
        if not rows[4].startswith("on:"):
            raise LogFormatError(f"config.txt: expected 'on:EVENT', found {rows[4]!r}")
        blocks: list[tuple[str, list[str]]] = []
        freq, mode, k = None, None, 4
        while k < len(rows):
            if not rows[k].startswith("on:"):
                raise LogFormatError(f"config.txt: expected 'on:EVENT', found {rows[k]!r}")
            ev, k = rows[k][3:], k + 1
            if ev == FN.USD_FIXED_EVENT:
                freq, mode, k = float(rows[k]), int(rows[k + 1]), k + 2
            names = []
            while k < len(rows) and not rows[k].startswith("on:"):
                names.append(rows[k])
                k += 1
            blocks.append((ev, names))
    except (IndexError, ValueError) as exc:
        raise LogFormatError(f"config.txt is malformed: {exc}") from exc
    fixed = [b for b in blocks if b[0] == FN.USD_FIXED_EVENT]
    if len(fixed) != 1:
        raise LogFormatError(f"config.txt: needs one on:{FN.USD_FIXED_EVENT} block, found "
                             f"{len(fixed)}")
    trig = tuple((ev, tuple(n)) for ev, n in blocks if ev != FN.USD_FIXED_EVENT)
    return UsdConfig(tuple(fixed[0][1]), FN.USD_FIXED_EVENT, freq, mode, buf, name, enable,
                     triggers=trig)


#: "brushed CF2.1 with RPM deck, PWM only, 500 Hz" (what real brushed CF2.1 flights log)
PRESETS: dict[str, UsdConfig] = {
    # 18 of the deck's 20 variables per event; the attitude comes from the mocap pose event
    "brushed-cf21-rpm": UsdConfig(
        LN.POS + FN.GYRO + FN.ACC_BODY + FN.RPM + FN.PWM + (FN.VBAT_MV,),
        triggers=((FN.USD_POSE_EVENT, FN.LOC_SRV),)),
}


class UsdStreamWriter:
    """Write records of one or more events as they happen; :meth:`close` adds the CRC."""

    def __init__(self, path: str | Path, events: dict[str, Sequence[str]]) -> None:
        self.path = Path(path)
        self._fh = open(self.path, "wb")
        self._crc = 0
        self._layout: dict[str, tuple[int, struct.Struct, list[bool]]] = {}
        head = bytearray([MAGIC]) + struct.pack("<HH", 2, len(events))
        trig_ids = iter(range(len(events)))
        for name, variables in events.items():
            eid = FN.USD_FIXED_EVENT_ID if name == FN.USD_FIXED_EVENT else next(trig_ids)
            codes = "".join(CTYPE_CODES[firmware_type(v)] for v in variables)
            bad = sorted({v for v, c in zip(variables, codes) if c not in _VALID_TYPES})
            if bad:
                self._fh.close()
                raise LogFormatError(f"{self.path}: no micro-SD type code for {bad}")
            head += struct.pack("<H", eid) + name.encode() + b"\x00"
            head += struct.pack("<H", len(variables))
            for v, c in zip(variables, codes):
                head += f"{v}({c})".encode() + b"\x00"
            self._layout[name] = (eid, struct.Struct("<HQ" + codes),
                                  [_RANGE.get(c) for c in codes])
        self._write(bytes(head))
        self.records = 0
        self.closed = False

    def _write(self, b: bytes) -> None:
        self._crc = zlib.crc32(b, self._crc)
        self._fh.write(b)

    def record(self, event: str, t_us: int, values: Sequence[float]) -> None:
        """One record; integer-typed values are rounded and saturated to their type."""
        eid, st, ranges = self._layout[event]
        vals = [float(v) if r is None else
                int(min(max(round(v) if np.isfinite(v) else 0, r[0]), r[1]))
                for v, r in zip(values, ranges)]
        self._write(st.pack(eid, int(t_us), *vals))
        self.records += 1

    def flush(self) -> None:
        self._fh.flush()

    def close(self) -> None:
        """Stop logging: write the CRC-32 trailer and close the file (idempotent)."""
        if self.closed:
            return
        self._fh.write(struct.pack("<I", self._crc))
        self._fh.close()
        self.closed = True


@dataclass
class DropModel:
    """Seeded runs of dropped records (buffer overflow): ``per_min`` runs per minute."""

    per_min: float
    run: tuple[int, int]
    rate_hz: float
    seed: int = 0
    _left: int = 0
    _rng: np.random.Generator = field(init=False)

    def __post_init__(self) -> None:
        self._rng = np.random.default_rng(self.seed)
        self.dropped_runs: list[tuple[int, int]] = []    #: (first record index, length)
        self._k = 0

    @property
    def dropping(self) -> bool:
        """True while a run of dropped records lasts (the buffer is full)."""
        return self._left > 0

    def drop(self) -> bool:
        """True if the next record is lost."""
        self._k += 1
        if self._left > 0:
            self._left -= 1
            return True
        p = self.per_min / 60.0 / self.rate_hz
        if p > 0 and self._rng.random() < p:
            n = int(self._rng.integers(self.run[0], self.run[1] + 1))
            self.dropped_runs.append((self._k, n))
            self._left = n - 1
            return True
        return False
