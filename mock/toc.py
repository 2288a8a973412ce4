"""Runtime TOCs (log and param): dense ids, firmware type bytes, CRCs derived from contents.

The CRC is cflib's cache key (crtp-protocol.md Pitfall 1): it is a chained CRC32 over
(type byte, group, name) of every entry, salted with ``b"log"`` / ``b"param"`` so that the two
TOCs never share a key, and it changes whenever a name or a type changes.
"""
from __future__ import annotations

import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field

from cfindi.errors import ConfigError
from cfindi.fw.toc import (
    LOG_TYPE_CODES, PARAM_CORE, PARAM_EXTENDED, PARAM_RO, PARAM_TYPE_CODES, STRUCT_FMT, c_value,
)

LOG_CODE_TYPES: dict[int, str] = {v: k for k, v in LOG_TYPE_CODES.items()}


def _split(name: str) -> tuple[str, str]:
    group, sep, var = name.partition(".")
    if not sep or not group or not var:
        raise ConfigError(f"TOC name {name!r} is not 'group.name'")
    if len(group) + len(var) > 24:
        raise ConfigError(f"TOC name {name!r}: group+name > 24 characters (fw limit)")
    return group, var


@dataclass(slots=True)
class LogEntry:
    """A log TOC entry; ``getter`` returns the current value in the storage type's unit."""

    ident: int
    group: str
    name: str
    ctype: str
    getter: Callable[[], float | int]

    @property
    def code(self) -> int:
        return LOG_TYPE_CODES[self.ctype]


@dataclass(slots=True)
class ParamEntry:
    """A param TOC entry with its current, default and (if stored) persistent value."""

    ident: int
    group: str
    name: str
    ctype: str
    default: float | int
    readonly: bool = False
    persistent: bool = False
    core: bool = False
    value: float | int = 0
    on_change: list[Callable[[ParamEntry], None]] = field(default_factory=list)

    @property
    def full_name(self) -> str:
        return f"{self.group}.{self.name}"

    @property
    def type_byte(self) -> int:
        t = PARAM_TYPE_CODES[self.ctype]
        if self.persistent:
            t |= PARAM_EXTENDED
        if self.core:
            t |= PARAM_CORE
        if self.readonly:
            t |= PARAM_RO
        return t

    @property
    def fmt(self) -> str:
        return STRUCT_FMT[self.ctype]

    def pack(self, value: float | int | None = None) -> bytes:
        """Value bytes, exactly sizeof(type)."""
        return struct.pack(self.fmt, self.value if value is None else value)


def coerce(ctype: str, value: float | int) -> float | int:
    """Convert ``value`` as C would store it in ``ctype`` (:func:`cfindi.fw.toc.c_value`)."""
    return c_value(ctype, value)


class LogToc:
    """The log TOC: entries in id order and the contents-derived CRC."""

    def __init__(self) -> None:
        self.entries: list[LogEntry] = []
        self.by_name: dict[str, LogEntry] = {}
        self._crc: int | None = None

    def add(self, full_name: str, ctype: str, getter: Callable[[], float | int]) -> LogEntry:
        """Append a variable; raises ConfigError for duplicates or bad names/types."""
        group, name = _split(full_name)
        if ctype not in LOG_TYPE_CODES:
            raise ConfigError(f"log type {ctype!r} of {full_name}")
        if full_name in self.by_name:
            raise ConfigError(f"duplicate log variable {full_name}")
        e = LogEntry(len(self.entries), group, name, ctype, getter)
        self.entries.append(e)
        self.by_name[full_name] = e
        self._crc = None
        return e

    @property
    def crc(self) -> int:
        if self._crc is None:
            self._crc = _crc(b"log", ((e.code, e.group, e.name) for e in self.entries))
        return self._crc

    def item_bytes(self, ident: int) -> bytes:
        """TOC item V2 payload after the ``[02, id]`` echo: type, group\\0, name\\0."""
        e = self.entries[ident]
        return bytes((e.code,)) + e.group.encode() + b"\0" + e.name.encode() + b"\0"


class ParamToc:
    """The param TOC plus the values (current, default, persistent store)."""

    def __init__(self) -> None:
        self.entries: list[ParamEntry] = []
        self.by_name: dict[str, ParamEntry] = {}
        self._crc: int | None = None

    def add(self, full_name: str, ctype: str, default: float | int, *, readonly: bool = False,
            persistent: bool = False, core: bool = False) -> ParamEntry:
        """Append a parameter whose value starts at ``default``."""
        group, name = _split(full_name)
        if ctype not in PARAM_TYPE_CODES:
            raise ConfigError(f"param type {ctype!r} of {full_name}")
        if full_name in self.by_name:
            raise ConfigError(f"duplicate parameter {full_name}")
        d = coerce(ctype, default)
        e = ParamEntry(len(self.entries), group, name, ctype, d, readonly, persistent, core, d)
        self.entries.append(e)
        self.by_name[full_name] = e
        self._crc = None
        return e

    def __getitem__(self, full_name: str) -> float | int:
        return self.by_name[full_name].value

    @property
    def crc(self) -> int:
        if self._crc is None:
            self._crc = _crc(b"param", ((e.type_byte, e.group, e.name) for e in self.entries))
        return self._crc

    def item_bytes(self, ident: int) -> bytes:
        e = self.entries[ident]
        return bytes((e.type_byte,)) + e.group.encode() + b"\0" + e.name.encode() + b"\0"


def _crc(salt: bytes, items) -> int:
    crc = zlib.crc32(salt)
    for code, group, name in items:
        crc = zlib.crc32(bytes((code,)) + group.encode() + b"." + name.encode() + b"\0", crc)
    return crc & 0xFFFFFFFF
