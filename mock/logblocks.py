"""Log blocks with the firmware's limits and conversions (fw ``log.c``).

16 blocks, 128 variables in total, 26 data bytes per block, periods in ms (START: 10 ms units),
24-bit millisecond timestamps, storage -> fetch type conversion (float->int truncates, int
fetch writes the low N bytes, FP16 = IEEE half).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

from cfindi.mock.crtp import E2BIG, EEXIST, ENOENT, ENOMEM
from cfindi.mock.toc import LOG_CODE_TYPES, LogEntry, LogToc

LOG_MAX_BLOCKS = 16
LOG_MAX_OPS = 128
LOG_MAX_LEN = 26

_SIZE = {1: 1, 2: 2, 3: 4, 4: 1, 5: 2, 6: 4, 7: 4, 8: 2}
_INT_FMT = {1: "<B", 2: "<H", 4: "<I"}


def convert(value: float | int, fetch_code: int) -> bytes:
    """Encode a stored value as the fetch type (fw logRunBlock semantics)."""
    if fetch_code == 7:
        return struct.pack("<f", float(value))
    if fetch_code == 8:
        try:
            return struct.pack("<e", float(value))
        except OverflowError:
            return struct.pack("<e", math.copysign(math.inf, float(value)))
    if isinstance(value, float):
        value = int(value) if math.isfinite(value) else 0  # C truncation toward zero
    n = _SIZE[fetch_code]
    return struct.pack(_INT_FMT[n], int(value) & ((1 << (8 * n)) - 1))


@dataclass(slots=True)
class LogBlock:
    """One block: ordered (TOC entry, fetch code) pairs and its schedule in sim milliseconds."""

    ident: int
    items: list[tuple[LogEntry, int]] = field(default_factory=list)
    period_ms: int = 0
    running: bool = False
    next_due_ms: float = math.inf

    @property
    def size(self) -> int:
        return sum(_SIZE[c] for _, c in self.items)

    def sample(self) -> bytes:
        return b"".join(convert(e.getter(), c) for e, c in self.items)


class LogBlocks:
    """The block table; every method returns the firmware's status code (0 or an errno)."""

    def __init__(self, toc: LogToc) -> None:
        self.toc = toc
        self.blocks: dict[int, LogBlock] = {}
        self.next_due_ms = math.inf

    @property
    def n_ops(self) -> int:
        return sum(len(b.items) for b in self.blocks.values())

    def reset(self) -> None:
        self.blocks.clear()
        self.next_due_ms = math.inf

    def create(self, ident: int, entries: bytes) -> int:
        if ident in self.blocks:
            return EEXIST
        if len(self.blocks) >= LOG_MAX_BLOCKS:
            return ENOMEM
        self.blocks[ident] = LogBlock(ident)
        status = self.append(ident, entries)
        if status:
            del self.blocks[ident]  # fw frees the block when the first append fails
        return status

    def append(self, ident: int, entries: bytes) -> int:
        block = self.blocks.get(ident)
        if block is None:
            return ENOENT
        new: list[tuple[LogEntry, int]] = []
        size = block.size
        # floor((len)/3) entries: cflib may leave one stray byte at the end (Pitfall 9)
        for k in range(len(entries) // 3):
            ltype, var_id = entries[3 * k], entries[3 * k + 1] | entries[3 * k + 2] << 8
            fetch = ltype & 0x0F
            if var_id == 0xFFFF or var_id >= len(self.toc.entries):
                return ENOENT  # raw memory addresses are not emulated
            if fetch not in LOG_CODE_TYPES:
                return ENOENT
            size += _SIZE[fetch]
            if size > LOG_MAX_LEN:
                return E2BIG
            if self.n_ops + len(new) + 1 > LOG_MAX_OPS:
                return ENOMEM
            new.append((self.toc.entries[var_id], fetch))
        block.items.extend(new)
        return 0

    def delete(self, ident: int) -> int:
        if self.blocks.pop(ident, None) is None:
            return ENOENT
        self._reschedule()
        return 0

    def start(self, ident: int, period_ms: int, now_ms: float) -> int:
        block = self.blocks.get(ident)
        if block is None:
            return ENOENT
        block.period_ms = period_ms
        block.running = True
        block.next_due_ms = now_ms + (period_ms if period_ms > 0 else 0)
        self._reschedule()
        return 0

    def stop(self, ident: int) -> int:
        block = self.blocks.get(ident)
        if block is None:
            return ENOENT
        block.running = False
        block.next_due_ms = math.inf
        self._reschedule()
        return 0

    def due(self, now_ms: float) -> list[tuple[int, bytes]]:
        """Blocks due at sim time ``now_ms``: [(id, payload after the header)], rescheduled.

        A block that fell behind by more than one period skips the missed samples (as the
        firmware's timer does) instead of bursting.
        """
        if now_ms < self.next_due_ms:
            return []
        ts = struct.pack("<I", int(now_ms) & 0xFFFFFF)[:3]
        out = []
        for b in self.blocks.values():
            if b.running and now_ms >= b.next_due_ms:
                out.append((b.ident, bytes((b.ident,)) + ts + b.sample()))
                if b.period_ms <= 0:
                    b.running = False
                    b.next_due_ms = math.inf
                else:
                    b.next_due_ms += b.period_ms
                    if b.next_due_ms <= now_ms:
                        b.next_due_ms = now_ms + b.period_ms
        self._reschedule()
        return out

    def _reschedule(self) -> None:
        self.next_due_ms = min((b.next_due_ms for b in self.blocks.values() if b.running),
                               default=math.inf)
