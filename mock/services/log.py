"""Port 5, logging (fw ``log.c``): TOC (ch 0), block control (ch 1); data goes out on ch 2."""
from __future__ import annotations

import struct
from collections.abc import Callable

from cfindi.mock.crtp import ENOEXEC, Port
from cfindi.mock.logblocks import LOG_MAX_BLOCKS, LOG_MAX_OPS, LogBlocks
from cfindi.mock.services import Reply

CH_TOC, CH_CONTROL, CH_DATA = 0, 1, 2
TOC_ITEM_V2, TOC_INFO_V2 = 2, 3
DELETE, START, STOP, RESET, CREATE_V2, APPEND_V2, START_V2 = 2, 3, 4, 5, 6, 7, 8


class LogService:
    """Answers every control command with exactly ``[cmd, blockId, status]``."""

    port = Port.LOG

    def __init__(self, blocks: LogBlocks, now_ms: Callable[[], float]) -> None:
        self.blocks = blocks
        self.toc = blocks.toc
        self._now_ms = now_ms
        self.toc_item_requests = 0  #: TOC item requests served (0 on a TOC-cache hit)

    def handle(self, ch: int, data: bytes, out: Reply) -> None:
        if not data:
            return
        cmd = data[0]
        if ch == CH_TOC:
            if cmd == TOC_INFO_V2:
                out(Port.LOG, CH_TOC, struct.pack("<BHIBB", TOC_INFO_V2, len(self.toc.entries),
                                                  self.toc.crc, LOG_MAX_BLOCKS, LOG_MAX_OPS))
            elif cmd == TOC_ITEM_V2 and len(data) >= 3:
                self.toc_item_requests += 1
                ident = data[1] | data[2] << 8
                if ident < len(self.toc.entries):
                    out(Port.LOG, CH_TOC, data[:3] + self.toc.item_bytes(ident))
                else:
                    out(Port.LOG, CH_TOC, bytes((TOC_ITEM_V2,)))
            # V1 commands 0/1 are not implemented by the firmware either: no answer
        elif ch == CH_CONTROL:
            self._control(cmd, data, out)

    def _control(self, cmd: int, data: bytes, out: Reply) -> None:
        ident = data[1] if len(data) >= 2 else 0
        b = self.blocks
        if cmd == RESET:
            b.reset()
            status = 0
        elif len(data) < 2:
            status = ENOEXEC
        elif cmd == CREATE_V2:
            status = b.create(ident, data[2:])
        elif cmd == APPEND_V2:
            status = b.append(ident, data[2:])
        elif cmd == DELETE:
            status = b.delete(ident)
        elif cmd == START and len(data) >= 3:
            status = b.start(ident, 10 * data[2], self._now_ms())
        elif cmd == START_V2 and len(data) >= 4:
            status = b.start(ident, data[2] | data[3] << 8, self._now_ms())
        elif cmd == STOP:
            status = b.stop(ident)
        else:
            status = ENOEXEC
        out(Port.LOG, CH_CONTROL, bytes((cmd, ident, status)))
