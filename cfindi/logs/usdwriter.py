"""Streaming micro-SD deck log writer (for the mock): firmware file format, ``config.txt``,
dropped-record runs.

File format: as :mod:`cfindi.logs.usdlog` reads it (the firmware decoder ``cfusdlog.py``):
header (magic 0xBC, version 2, event table with ``name(type)`` variable specs), then records
``uint16 event id, uint64 timestamp [µs]`` + the values packed little-endian in their firmware
types, then a CRC-32 trailer written when logging stops. A writer that is never closed leaves a
file without trailer, as a deck that lost power does.

``config.txt`` (the deck's configuration file, read at boot)::

    1          # version
    4096       # buffer size in bytes
    log        # file name
    0          # enable on startup (0/1)
    on:fixedFrequency
    500        # frequency
    1          # mode (0: disabled, 1: synchronous stabilizer, 2: asynchronous)
    gyro.x
    ...

Dropped records: when the deck's buffer overflows it loses a run of consecutive records; the
writer drops runs of ``drop_run`` records at ``drops_per_min`` runs per minute (seeded).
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
_EXTRA_TYPES = {**{n: "uint32_t" for n in FN.PWM}, **{n: "uint16_t" for n in FN.RPM}}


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
    """One event of the deck's configuration, plus the drop model and buffer size."""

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

    def validate(self) -> UsdConfig:
        if self.mode not in (0, 1, 2):
            raise ConfigError(f"micro-SD mode {self.mode}: 0 disabled, 1 synchronous, 2 async")
        if not (0 < self.frequency_hz <= 1000):
            raise ConfigError(f"micro-SD frequency {self.frequency_hz} Hz: use (0, 1000]")
        if not self.variables:
            raise ConfigError("micro-SD config without variables")
        for n in self.variables:
            firmware_type(n)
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
        return "\n".join(lines + list(self.variables)) + "\n"


def parse_config_txt(text: str) -> UsdConfig:
    """Read a deck ``config.txt`` (first event only); LogFormatError for a malformed file."""
    rows = [ln.split("#", 1)[0].strip() for ln in text.splitlines()]
    rows = [r for r in rows if r]
    try:
        if rows[0] != "1":
            raise LogFormatError(f"config.txt version {rows[0]!r}: only version 1 is known")
        buf, name, enable = int(rows[1]), rows[2], int(rows[3])
        if not rows[4].startswith("on:"):
            raise LogFormatError(f"config.txt: expected 'on:EVENT', found {rows[4]!r}")
        event, freq, mode = rows[4][3:], float(rows[5]), int(rows[6])
    except (IndexError, ValueError) as exc:
        raise LogFormatError(f"config.txt is malformed: {exc}") from exc
    var = []
    for r in rows[7:]:
        if r.startswith("on:"):
            break
        var.append(r)
    return UsdConfig(tuple(var), event, freq, mode, buf, name, enable)


#: "brushed CF2.1 with RPM deck, PWM only, 500 Hz" (what the real flights of issue 11 logged)
PRESETS: dict[str, UsdConfig] = {
    "brushed-cf21-rpm": UsdConfig(
        LN.POS + LN.QUAT + LN.VEL + FN.GYRO + FN.ACC_BODY + FN.RPM + FN.PWM
        + (FN.VBAT_MV,)),
}


class UsdStreamWriter:
    """Write records of one or more events as they happen; :meth:`close` adds the CRC."""

    def __init__(self, path: str | Path, events: dict[str, Sequence[str]]) -> None:
        self.path = Path(path)
        self._fh = open(self.path, "wb")
        self._crc = 0
        self._layout: dict[str, tuple[int, struct.Struct, list[bool]]] = {}
        head = bytearray([MAGIC]) + struct.pack("<HH", 2, len(events))
        for eid, (name, variables) in enumerate(events.items(), start=1):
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
