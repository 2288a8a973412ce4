"""Runtime TOCs (log and param) on the link: dense ids, firmware type bytes, CRCs from contents.

The CRC is cflib's cache key (crtp-protocol.md Pitfall 1): it is a chained CRC32 over
(type byte, group, name) of every entry, salted with ``b"log"`` / ``b"param"`` so that the two
TOCs never share a key, and it changes whenever a name or a type changes.
"""
from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass

from cfindi.errors import ConfigError
from cfindi.fw.params import ParamEntry, ParamStore, split_name
from cfindi.fw.toc import LOG_TYPE_CODES

LOG_CODE_TYPES: dict[int, str] = {v: k for k, v in LOG_TYPE_CODES.items()}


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


class LogToc:
    """The log TOC: entries in id order and the contents-derived CRC."""

    def __init__(self) -> None:
        self.entries: list[LogEntry] = []
        self.by_name: dict[str, LogEntry] = {}
        self._crc: int | None = None

    def add(self, full_name: str, ctype: str, getter: Callable[[], float | int]) -> LogEntry:
        """Append a variable; raises ConfigError for duplicates or bad names/types."""
        group, name = split_name(full_name)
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
    """The param TOC as the link sees it (ids, type bytes, CRC) over the mock's one
    :class:`cfindi.fw.params.ParamStore` (which holds the entries, their order and values)."""

    def __init__(self, store: ParamStore) -> None:
        self.store = store
        self._crc: tuple[int, int] | None = None  # (number of entries, CRC)

    @property
    def entries(self) -> list[ParamEntry]:
        return self.store.entries

    @property
    def by_name(self) -> dict[str, ParamEntry]:
        return self.store.by_name

    @property
    def crc(self) -> int:
        n = len(self.store.entries)
        if self._crc is None or self._crc[0] != n:
            self._crc = (n, _crc(b"param", ((e.type_byte, e.group, e.name)
                                            for e in self.store.entries)))
        return self._crc[1]

    def item_bytes(self, ident: int) -> bytes:
        e = self.store.entries[ident]
        return bytes((e.type_byte,)) + e.group.encode() + b"\0" + e.name.encode() + b"\0"


def _crc(salt: bytes, items) -> int:
    crc = zlib.crc32(salt)
    for code, group, name in items:
        crc = zlib.crc32(bytes((code,)) + group.encode() + b"." + name.encode() + b"\0", crc)
    return crc & 0xFFFFFFFF
