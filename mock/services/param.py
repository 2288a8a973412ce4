"""Port 2, parameters (fw ``param_logic.c``): TOC, read, write, misc (set-by-name, persistence)."""
from __future__ import annotations

import struct

from cfindi.fw.params import ParamEntry, ParamStore
from cfindi.fw.toc import STRUCT_FMT
from cfindi.mock.crtp import EACCES, EINVAL, ENOENT, Port
from cfindi.mock.params import Eeprom
from cfindi.mock.services import Reply
from cfindi.mock.toc import ParamToc

CH_TOC, CH_READ, CH_WRITE, CH_MISC = 0, 1, 2, 3
TOC_ITEM_V2, TOC_INFO_V2 = 2, 3
(SETBYNAME, VALUE_UPDATED, GET_EXT_TYPE, PERSIST_STORE, PERSIST_GET_STATE, PERSIST_CLEAR,
 GET_DEFAULT, GET_EXT_TYPE_V2, GET_DEFAULT_V2) = range(9)


class ParamService:
    """Exact-length replies; one reply per request (none for writes to read-only params)."""

    port = Port.PARAM

    def __init__(self, store: ParamStore, eeprom: Eeprom, toc: ParamToc) -> None:
        self.store = store
        self.eeprom = eeprom
        self.toc = toc
        self.toc_item_requests = 0  #: TOC item requests served (0 on a TOC-cache hit)

    def _entry(self, data: bytes, offset: int) -> ParamEntry | None:
        if len(data) < offset + 2:
            return None
        ident = data[offset] | data[offset + 1] << 8
        return self.toc.entries[ident] if ident < len(self.toc.entries) else None

    def handle(self, ch: int, data: bytes, out: Reply) -> None:
        if not data:
            return
        if ch == CH_TOC:
            cmd = data[0]
            if cmd == TOC_INFO_V2:
                out(Port.PARAM, CH_TOC, struct.pack("<BHI", TOC_INFO_V2, len(self.toc.entries),
                                                    self.toc.crc))
            elif cmd == TOC_ITEM_V2 and len(data) >= 3:
                self.toc_item_requests += 1
                e = self._entry(data, 1)
                out(Port.PARAM, CH_TOC, data[:3] + self.toc.item_bytes(e.ident) if e
                    else bytes((TOC_ITEM_V2,)))
        elif ch == CH_READ and len(data) >= 2:
            e = self._entry(data, 0)
            if e is None:
                out(Port.PARAM, CH_READ, data[:2] + bytes((ENOENT,)))
            else:
                out(Port.PARAM, CH_READ, data[:2] + b"\0" + e.pack())
        elif ch == CH_WRITE and len(data) >= 2:
            self._write(data, out)
        elif ch == CH_MISC:
            self._misc(data, out)

    def _write(self, data: bytes, out: Reply) -> None:
        e = self._entry(data, 0)
        if e is None:
            out(Port.PARAM, CH_WRITE, data[:2] + bytes((ENOENT,)))
            return
        if e.readonly:
            return  # fw: no reply at all
        size = struct.calcsize(e.fmt)
        raw = data[2:2 + size]
        if len(raw) < size:
            return  # truncated write: ignored, state untouched
        self.store.set(e, struct.unpack(e.fmt, raw)[0])
        out(Port.PARAM, CH_WRITE, data[:2] + e.pack())

    def _misc(self, data: bytes, out: Reply) -> None:
        cmd = data[0]
        if cmd == SETBYNAME:
            self._set_by_name(data, out)
            return
        if cmd not in (GET_EXT_TYPE, PERSIST_STORE, PERSIST_GET_STATE, PERSIST_CLEAR,
                       GET_DEFAULT, GET_EXT_TYPE_V2, GET_DEFAULT_V2) or len(data) < 3:
            return
        e = self._entry(data, 1)
        head = data[:3]
        if e is None:
            out(Port.PARAM, CH_MISC, head + bytes((ENOENT,)))
        elif cmd == GET_EXT_TYPE:
            out(Port.PARAM, CH_MISC, head + bytes((1 if e.persistent else ENOENT,)))
        elif cmd == GET_EXT_TYPE_V2:
            out(Port.PARAM, CH_MISC, head + (b"\0\x01" if e.persistent else bytes((ENOENT,))))
        elif cmd == GET_DEFAULT:
            out(Port.PARAM, CH_MISC, head + e.pack(e.default))
        elif cmd == GET_DEFAULT_V2:
            out(Port.PARAM, CH_MISC, head + b"\0" + e.pack(e.default))
        elif cmd == PERSIST_STORE:
            out(Port.PARAM, CH_MISC, head + bytes((0 if self.eeprom.store(e) else ENOENT,)))
        elif cmd == PERSIST_CLEAR:
            out(Port.PARAM, CH_MISC, head + bytes((0 if self.eeprom.clear(e) else ENOENT,)))
        elif cmd == PERSIST_GET_STATE:
            if not e.persistent:
                out(Port.PARAM, CH_MISC, head + bytes((ENOENT,)))
                return
            stored = self.eeprom.stored_value(e)
            body = b"\0" + e.pack(e.default) if stored is None else b"\x01" + e.pack(
                e.default) + e.pack(stored)
            out(Port.PARAM, CH_MISC, head + body)

    def _set_by_name(self, data: bytes, out: Reply) -> None:
        parts = data[1:].split(b"\0", 2)
        if len(parts) < 3 or not parts[2]:
            return
        group, name, rest = parts
        head = b"\0" + group + b"\0" + name + b"\0"
        try:
            full = f"{group.decode('ascii')}.{name.decode('ascii')}"
        except UnicodeDecodeError:
            out(Port.PARAM, CH_MISC, head + bytes((ENOENT,)))
            return
        e = self.toc.by_name.get(full)
        if e is None:
            status = ENOENT
        elif e.readonly:
            status = EACCES
        elif rest[0] != e.type_byte & 0x0F:
            status = EINVAL
        else:
            fmt = STRUCT_FMT[e.ctype]
            raw = rest[1:1 + struct.calcsize(fmt)]
            if len(raw) < struct.calcsize(fmt):
                status = EINVAL
            else:
                self.store.set(e, struct.unpack(fmt, raw)[0])
                status = 0
        out(Port.PARAM, CH_MISC, head + bytes((status,)))
